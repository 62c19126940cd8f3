"""The tracker on the simulator's realistic look, open loop: how well it follows the truth.

    python bench/realistic_tracking.py [--scenarios touch grasp_extract slip]
        [--modes tracker hsv_box hsv_box_learned] [--look realistic] [--seed 0] [--json out.json]
        [--save PREFIX] [--near-contact-fit on|off]

Each scenario runs its scripted experiment (the pressures and arm commands of
``bench/world_step.py``'s SCENARIOS, 1/30 s a step) in ``World.from_scenario(name, seed,
look)``; the tracker sees every frame and nothing it does feeds back (open loop). The modes:

- ``tracker``: ``SnakeTracker`` with its default parameters, every object given by the
  polygon of frame 0's truth (so appearance ``auto``: the histogram model);
- ``hsv_box_learned``: the paper's HSV box as the paper made it, learned inside frame 0's
  true outline of each object (what a user of that mode gets on a scene without names for
  its colours);
- ``hsv_box``: the paper's HSV box, every object given by the scenario's colour range
  (``Scenario.color_ranges``) and initialised from it.

Per scenario and mode it prints, per object, the mean and minimum IoU with the true outline
and the mean and 95th percentile boundary error (mean distance of the outline's points to the
true outline, px), and frames without a snake; per finger|object pair, the first frame the
true outlines are less than 1 px apart and the first frame the snakes' outlines are
(``grasp_common.collision.outline_distance``), whether the snake's is at most one frame late
and not early (``ok``), and the share of frames on which the two agree; the mean error of the
snakes' distance where the truth's is under 20 px (> 0: the snakes think they are further
apart); the time of ``SnakeTracker.process`` per frame (median, p95). The targets (default
tracker): IoU ≥ 0.90 and boundary ≤ 1 px for every object, contact within one frame for
finger1|bolt and finger2|bolt in grasp_extract and slip and finger1|block in touch.

``--save PREFIX`` writes a few frames as PNGs (truth green, snakes magenta). Takes no data
folder: the simulator makes the frames. OpenCV runs on one thread.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from world_step import DT, SCENARIOS

from fma_sim_camera.world import World
from grasp_bringup.reporting.figures import polygon_iou, signed_boundary
from grasp_common.collision import outline_distance
from grasp_vision_snakes.algorithm.colour_model import HsvRange
from grasp_vision_snakes.algorithm.tracker import ObjectSpec, SnakeTracker, TrackerParameters

CONTACT_PX = 1.0
NEAR_PX = 20.0
#: The pairs whose contact the targets are about, per scenario.
TARGET_PAIRS = {'grasp_extract': ['finger1|bolt', 'finger2|bolt'],
                'slip': ['finger1|bolt', 'finger2|bolt'], 'touch': ['finger1|block']}
SAVED_FRAMES = (0, 60, 100, 120)


def _specs(world: World, first_truth: dict[str, np.ndarray], mode: str) -> list[ObjectSpec]:
    if mode == 'hsv_box':
        ranges = world.scenario.color_ranges()
        return [ObjectSpec(n, colour=HsvRange.from_list(ranges[n]), appearance='hsv_box')
                for n in world.tracked_names]
    if mode == 'hsv_box_learned':
        return [ObjectSpec(n, polygon=first_truth[n], appearance='hsv_box')
                for n in world.tracked_names]
    return [ObjectSpec(n, polygon=first_truth[n]) for n in world.tracked_names]


def _save(prefix: str, scenario: str, mode: str, index: int, image: np.ndarray,
          truth: dict[str, np.ndarray], snakes: dict[str, np.ndarray | None]) -> None:
    picture = image.copy()
    for name, outline in truth.items():
        cv2.polylines(picture, [np.round(outline).astype(np.int32)], True, (0, 255, 0), 1)
        snake = snakes.get(name)
        if snake is not None:
            cv2.polylines(picture, [np.round(snake).astype(np.int32)], True, (255, 0, 255), 1)
    cv2.imwrite(f'{prefix}_{scenario}_{mode}_{index}.png', cv2.cvtColor(picture, cv2.COLOR_RGB2BGR))


def run(scenario: str, mode: str, look: str, seed: int, save: str = '',
        near_contact_fit: bool = True) -> dict:
    """One open-loop run: the figures of one scenario and mode."""
    world = World.from_scenario(scenario, seed, look=look)
    frame = world.frame()
    tracker = SnakeTracker(_specs(world, frame.truth, mode),
                           TrackerParameters(near_contact_fit=near_contact_fit))
    steps = [step for _, phase in SCENARIOS[scenario]() for step in phase]
    names = list(world.tracked_names)
    pairs = [(f.name, o.name) for f in world.scenario.fingers for o in world.scenario.objects]
    ious: dict[str, list[float]] = {n: [] for n in names}
    errors: dict[str, list[float]] = {n: [] for n in names}
    lost = dict.fromkeys(names, 0)
    true_contact, seen_contact, distance_errors, times = [], [], [], []
    for index, (pressures, z) in enumerate([({}, 0.0), *steps]):
        if index:
            frame = world.step(DT, pressures, z)
        start = time.perf_counter()
        results = tracker.process(frame.image)
        times.append(time.perf_counter() - start)
        snakes = {r.name: r.polygon for r in results}
        for name in names:
            snake = snakes[name]
            if snake is None:
                lost[name] += 1
                continue
            ious[name].append(polygon_iou(snake, frame.truth[name]))
            errors[name].append(signed_boundary(snake, frame.truth[name])[0])
        truths, seens = [], []
        for finger, obj in pairs:
            true_distance = outline_distance(frame.truth[finger], frame.truth[obj])
            a, b = snakes[finger], snakes[obj]
            seen_distance = np.inf if a is None or b is None else outline_distance(a, b)
            truths.append(true_distance < CONTACT_PX)
            seens.append(seen_distance < CONTACT_PX)
            if true_distance < NEAR_PX and np.isfinite(seen_distance):
                distance_errors.append(seen_distance - true_distance)
        true_contact.append(truths)
        seen_contact.append(seens)
        if save and index in (*SAVED_FRAMES, len(steps) - 50):
            _save(save, scenario, mode, index, frame.image, frame.truth, snakes)
    true_array, seen_array = np.array(true_contact), np.array(seen_contact)
    objects = {
        name: {
            'iou_mean': float(np.mean(ious[name])) if ious[name] else float('nan'),
            'iou_min': float(np.min(ious[name])) if ious[name] else float('nan'),
            'boundary_mean_px': float(np.mean(errors[name])) if errors[name] else float('nan'),
            'boundary_p95_px': float(np.percentile(errors[name], 95)) if errors[name]
            else float('nan'),
            'frames_lost': lost[name],
        } for name in names
    }
    contacts = {}
    for k, (finger, obj) in enumerate(pairs):
        true_frames = np.flatnonzero(true_array[:, k])
        seen_frames = np.flatnonzero(seen_array[:, k])
        true_first = int(true_frames[0]) if len(true_frames) else None
        seen_first = int(seen_frames[0]) if len(seen_frames) else None
        ok = (true_first is None and seen_first is None) or (
            true_first is not None and seen_first is not None
            and 0 <= seen_first - true_first <= 1)
        contacts[f'{finger}|{obj}'] = {
            'true_first': true_first, 'seen_first': seen_first, 'ok': bool(ok),
            'frames_agree': float(np.mean(true_array[:, k] == seen_array[:, k])),
        }
    return {
        'objects': objects, 'contacts': contacts, 'frames': len(times),
        'near_contact_distance_error_px': float(np.mean(distance_errors))
        if distance_errors else float('nan'),
        'ms_per_frame_median': 1000 * float(np.median(times)),
        'ms_per_frame_p95': 1000 * float(np.percentile(times, 95)),
    }


def print_table(scenario: str, mode: str, figures: dict) -> None:
    print(f'\n{scenario} — {mode} ({figures["frames"]} frames, '
          f'{figures["ms_per_frame_median"]:.1f} ms/frame median, '
          f'p95 {figures["ms_per_frame_p95"]:.1f})')
    print(f'  {"object":10s} {"IoU mean":>8s} {"IoU min":>8s} {"bnd mean":>8s} '
          f'{"bnd p95":>8s} {"lost":>5s}')
    for name, o in figures['objects'].items():
        print(f'  {name:10s} {o["iou_mean"]:8.3f} {o["iou_min"]:8.3f} '
              f'{o["boundary_mean_px"]:8.2f} {o["boundary_p95_px"]:8.2f} {o["frames_lost"]:5d}')
    print(f'  {"contact":16s} {"true":>5s} {"seen":>5s} {"ok":>4s} {"agree":>6s}')
    for pair, c in figures['contacts'].items():
        target = '*' if pair in TARGET_PAIRS.get(scenario, []) else ' '
        print(f'  {pair:15s}{target} {c["true_first"]!s:>5s} {c["seen_first"]!s:>5s} '
              f'{"yes" if c["ok"] else "NO":>4s} {c["frames_agree"]:6.3f}')
    print(f'  near-contact distance error {figures["near_contact_distance_error_px"]:+.2f} px '
          f'(* a target pair)')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenarios', nargs='+', default=['grasp_extract', 'touch', 'slip'],
                        choices=sorted(SCENARIOS))
    parser.add_argument('--modes', nargs='+', default=['tracker', 'hsv_box'],
                        choices=['tracker', 'hsv_box', 'hsv_box_learned'])
    parser.add_argument('--look', default='realistic')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--json', type=Path, help='write the figures here')
    parser.add_argument('--save', default='', help='write a few frames as PREFIX_*.png')
    parser.add_argument('--near-contact-fit', choices=['on', 'off'], default='on',
                        help="the tracker's near_contact_fit (default on, as the tracker's)")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    figures: dict[str, dict[str, dict]] = {}
    for scenario in args.scenarios:
        for mode in args.modes:
            result = run(scenario, mode, args.look, args.seed, args.save,
                         args.near_contact_fit == 'on')
            figures.setdefault(scenario, {})[mode] = result
            print_table(scenario, mode, result)
    if args.json:
        args.json.write_text(json.dumps({'look': args.look, 'seed': args.seed,
                                         'scenarios': figures}, indent=2))


if __name__ == '__main__':
    main()
