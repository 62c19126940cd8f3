#!/usr/bin/env python3
"""The greedy fit compiled (numba) against the numpy reference, in one run: tracker time a frame.

The simulator's grasp_extract scenario (flat look, 640×480) as the live loop's replay drives
it: the fingers close on the bolt and lift it, 15 steps a second. The frames are rendered
first; then ``SnakeTracker.process`` runs on them with ``kernel: numpy`` and ``kernel:
numba``, one tracker each, taking turns on every frame (the order alternating), ``--rounds``
times with fresh trackers, for 1 object
(finger1) and 3 (finger1, finger2, bolt; the HSV boxes of the scenario, as the live loop
configures the node). Each stage of a frame is timed by wrapping the function the tracker
calls (a few µs each): the fit, the features, the judgement, the sub-pixel outline. Frames 0
and 1 (the initialisation from colour) are left out. OpenCV, BLAS and OpenMP on one thread.

    source tools/env.sh && python bench/greedy_kernel.py [--frames 60] [--rounds 3] [--quick]

Prints, per object count and kernel, the median ms a frame of the whole frame and of each
stage, and the ratios numpy / numba; checks that both kernels tracked the same polygons;
writes bench/out/greedy_kernel.json (its ``summary``: the ratios for 3 objects, which
``run_all.py`` puts among the headline figures). On a shared machine compare the ratios, not
the times of different runs. ``--quick``: 30 frames, 2 rounds.
"""

from __future__ import annotations

import os

for _variable in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_variable, '1')  # before numpy is imported: one thread

import argparse  # noqa: E402
from collections import defaultdict  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
from live_loop import replay_frames  # noqa: E402
import numpy as np  # noqa: E402
from tracker_stages import timed  # noqa: E402

from grasp_vision_snakes.algorithm import greedy_backend, tracker  # noqa: E402
from grasp_vision_snakes.algorithm.colour_model import HsvRange  # noqa: E402

OUT = Path(__file__).resolve().parent / 'out'
OBJECTS = ('finger1', 'finger2', 'bolt')
KERNELS = ('numpy', 'numba')
STAGES = (
    # (label, owner, attribute): the function of ``owner`` timed as stage ``label``
    ('frame', tracker.SnakeTracker, 'process'),
    ('fit', tracker, 'fit_snakes'),
    ('features', tracker, 'compute_feature_maps'),
    ('judge', tracker.SnakeTracker, '_judge'),
    ('sub-pixel outline', tracker.SnakeTracker, '_refine'),
)
SKIPPED = 2  # the first frames: initialisation from colour


def render_frames(count: int) -> tuple[list[np.ndarray], dict[str, list[int]]]:
    """grasp_extract's frames as bench/live_loop.py replays them, and the colour ranges."""
    world, frames = replay_frames(count)
    return frames, world.scenario.color_ranges()


class StageClock:
    """Wraps the functions of STAGES with timers; :meth:`take` gives each stage's ms since
    the last call (the frame just tracked)."""

    def __init__(self) -> None:
        self.calls: dict[str, list[float]] = {label: [] for label, _, _ in STAGES}
        self._originals = [(owner, name, getattr(owner, name)) for _, owner, name in STAGES]
        for label, owner, name in STAGES:
            setattr(owner, name, timed(getattr(owner, name), self.calls[label]))

    def take(self) -> dict[str, float]:
        spent = {label: 1e3 * sum(calls) for label, calls in self.calls.items()}
        for calls in self.calls.values():
            calls.clear()
        return spent

    def restore(self) -> None:
        for owner, name, function in self._originals:
            setattr(owner, name, function)


def same_polygons(a: list[list], b: list[list]) -> bool:
    return all(
        (p is None and q is None) or (p is not None and q is not None and np.array_equal(p, q))
        for frame_a, frame_b in zip(a, b, strict=True)
        for p, q in zip(frame_a, frame_b, strict=True))


def measure(frames: list[np.ndarray], ranges: dict[str, list[int]], names: tuple[str, ...],
            rounds: int) -> dict:
    """Both kernels over ``frames``, ``rounds`` times (a fresh tracker each): each frame is
    tracked by one and then the other, the order changing every frame, so that the load of
    a shared machine falls on both alike."""
    specs = [tracker.ObjectSpec(n, colour=HsvRange.from_list(ranges[n]), appearance='hsv_box')
             for n in names]
    times: dict[str, dict[str, list[float]]] = {k: defaultdict(list) for k in KERNELS}
    tracked: dict[str, list[list]] = {k: [] for k in KERNELS}
    clock = StageClock()
    try:
        for round_index in range(rounds):
            trackers = {k: tracker.SnakeTracker(specs, tracker.with_greedy(
                tracker.TrackerParameters(), kernel=k)) for k in KERNELS}
            for index, frame in enumerate(frames):
                turn = KERNELS if (index + round_index) % 2 == 0 else KERNELS[::-1]
                for kernel in turn:
                    results = trackers[kernel].process(frame)
                    spent = clock.take()
                    if round_index == 0:
                        tracked[kernel].append([r.polygon for r in results])
                    if index >= SKIPPED:
                        for label, ms in spent.items():
                            times[kernel][label].append(ms)
    finally:
        clock.restore()
    medians = {k: {label: float(np.median(values)) for label, values in times[k].items()}
               for k in KERNELS}
    for figures in medians.values():
        figures['other'] = figures['frame'] - sum(
            figures[label] for label, _, _ in STAGES[1:])
    return {'objects': list(names), 'frames': len(frames) - SKIPPED, 'rounds': rounds,
            'median_ms': medians,
            'p95_frame_ms': {k: float(np.percentile(times[k]['frame'], 95)) for k in KERNELS},
            'ratio_frame': medians['numpy']['frame'] / medians['numba']['frame'],
            'ratio_fit': medians['numpy']['fit'] / medians['numba']['fit'],
            'same_polygons': same_polygons(tracked['numpy'], tracked['numba'])}


def print_table(figures: dict) -> None:
    labels = [label for label, _, _ in STAGES] + ['other']
    count = len(figures['objects'])
    print(f'\n{count} object{"s" if count > 1 else ""} ({", ".join(figures["objects"])}): '
          f'{figures["frames"]} frames × {figures["rounds"]} rounds, median ms a frame')
    print(f'  {"kernel":<8}' + ''.join(f'{label:>19}' for label in labels) + f'{"p95 frame":>11}')
    for kernel in KERNELS:
        row = figures['median_ms'][kernel]
        frame = row['frame']
        cells = [f'{row[label]:7.3f}' + (f' ({row[label] / frame:4.0%})' if label != 'frame'
                                         else ' ' * 7) for label in labels]
        print(f'  {kernel:<8}' + ''.join(f'{cell:>19}' for cell in cells)
              + f'{figures["p95_frame_ms"][kernel]:11.3f}')
    print(f'  numpy / numba: frame {figures["ratio_frame"]:.2f}×, fit {figures["ratio_fit"]:.2f}×'
          f'; the same polygons on every frame: {"yes" if figures["same_polygons"] else "NO"}')


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=60, help='frames of grasp_extract')
    parser.add_argument('--rounds', type=int, default=3, help='passes per kernel')
    parser.add_argument('--quick', action='store_true', help='30 frames, 2 rounds')
    args = parser.parse_args()
    if args.quick:
        args.frames, args.rounds = 30, 2
    cv2.setNumThreads(1)
    started = time.perf_counter()
    choice = greedy_backend.warm_up('numba')
    warm = time.perf_counter() - started
    print(f'{choice.describe()}; warm-up (import numba, load or compile the kernel) '
          f'{warm:.2f} s')
    if choice.used != 'numba':
        raise SystemExit('numba is needed for this comparison')
    frames, ranges = render_frames(args.frames)
    print(f'grasp_extract, flat look, 640×480: {len(frames)} frames rendered')
    results: dict = {'warm_up_s': warm}
    for names in (OBJECTS[:1], OBJECTS):
        figures = measure(frames, ranges, names, args.rounds)
        print_table(figures)
        results[f'{len(names)}_objects'] = figures
    three = results['3_objects']
    results['summary'] = {
        'fit_speedup_numba_three_objects': round(three['ratio_fit'], 2),
        'frame_speedup_numba_three_objects': round(three['ratio_frame'], 2),
        'frame_ms_numba_three_objects': round(three['median_ms']['numba']['frame'], 3),
        'frame_ms_numpy_three_objects': round(three['median_ms']['numpy']['frame'], 3),
        'fit_speedup_numba_one_object': round(results['1_objects']['ratio_fit'], 2),
        'same_polygons': three['same_polygons'] and results['1_objects']['same_polygons'],
    }
    OUT.mkdir(exist_ok=True)
    (OUT / 'greedy_kernel.json').write_text(json.dumps(results, indent=2))
    if not results['summary']['same_polygons']:
        raise SystemExit('the kernels tracked different polygons')


if __name__ == '__main__':
    main()
