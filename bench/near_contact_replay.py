"""The snakes' distance near contact, replayed from demo bags against their ground truth.

    python bench/near_contact_replay.py BAG [BAG ...] [--near-contact-fit on|off]

Each bag is a demo run (``runs/<run>/<scenario>_<look>/bag``): its camera frames are tracked
again, offline, by ``SnakeTracker`` with its default parameters, every object started from
its true outline on the first frame (realistic look: the histogram model, as the demo gives
it; flat look: the scenario's colour ranges). For every pair whose true outlines come
within 3 px (a finger and the object it grasps) it compares the snakes' distance with the
truth's on the same frame and prints:

- the error (snakes − truth, px) where the true distance is between 0.3 and 3 px: the frames
  on which contact is decided; mean, standard deviation and largest;
- per approach (each time the true distance falls under the 1 px contact threshold), the
  frames from the truth's crossing to the snakes' nearest one (negative: early).

The bag's frames are what the tracker saw live only when the demo ran with ``--record-raw``;
its default JPEG stream (quality 90) is harder on narrow gaps (about twice the error). The
flat look's replays err several times more than its live runs even on raw frames (the live
tracker is set up from the scenario file, not from the true outlines; not chased): compare
realistic-look bags.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from grasp_bringup.plan import tracked_objects
from grasp_bringup.reporting.bag_data import iter_images, load_run
from grasp_bringup.reporting.figures import true_distances
from grasp_common.collision import outline_distance
from grasp_vision_snakes.algorithm.colour_model import HsvRange
from grasp_vision_snakes.algorithm.tracker import ObjectSpec, SnakeTracker, TrackerParameters

CONTACT_PX = 1.0
NEAR_RANGE_PX = (0.3, 3.0)
#: A snakes' crossing counts for the truth's within this many frames.
WINDOW_FRAMES = 30


@dataclass
class PairTrace:
    """One pair's true and seen distance on every frame of a run."""

    bag: str
    pair: str
    truth: np.ndarray
    seen: np.ndarray

    def near_errors(self) -> np.ndarray:
        near = (self.truth > NEAR_RANGE_PX[0]) & (self.truth < NEAR_RANGE_PX[1])
        return (self.seen - self.truth)[near]

    def delays(self) -> list[int | None]:
        """Per true crossing of the threshold, the frames to the snakes' nearest crossing."""
        true_under, seen_under = self.truth < CONTACT_PX, self.seen < CONTACT_PX
        seen_onsets = np.flatnonzero(seen_under[1:] & ~seen_under[:-1]) + 1
        found: list[int | None] = []
        for onset in np.flatnonzero(true_under[1:] & ~true_under[:-1]) + 1:
            near = seen_onsets[np.abs(seen_onsets - onset) <= WINDOW_FRAMES]
            found.append(int(near[np.argmin(np.abs(near - onset))] - onset) if len(near)
                         else None)
        return found


def _specs(data, objects: list[str], stamp: int) -> list[ObjectSpec]:
    colours: dict[str, HsvRange] = {}
    if data.look != 'realistic' and data.scenario:
        _, ranges = tracked_objects(data.scenario, 0)
        colours = {n: HsvRange.from_list(list(ranges[n])) for n in objects if n in ranges}
    return [ObjectSpec(n, polygon=data.truth[n].by_stamp[stamp][1], colour=colours.get(n),
                       appearance='hsv_box' if n in colours else 'histogram')
            for n in objects]


def replay(bag: Path, params: TrackerParameters) -> list[PairTrace]:
    """The distances of every pair that comes near over ``bag``, tracked again."""
    data = load_run(bag)
    if data.camera_topic is None:
        raise SystemExit(f'{bag}: no camera frames')
    objects = list(data.truth)
    truth = {(a, b): true_distances(data, a, b) for i, a in enumerate(objects)
             for b in objects[i + 1:]}
    truth = {p: d for p, d in truth.items() if min(d.values(), default=np.inf) < NEAR_RANGE_PX[1]}
    pairs = list(truth)
    tracker = None
    rows: list[list[tuple[float, float]]] = []
    for stamp, _, rgb in iter_images(bag, data.camera_topic):
        if any(stamp not in data.truth[n].by_stamp for n in objects):
            continue
        if tracker is None:
            tracker = SnakeTracker(_specs(data, objects, stamp), params)
        polygons = {r.name: r.polygon for r in tracker.process(rgb)}
        rows.append([(truth[p][stamp], outline_distance(polygons[p[0]], polygons[p[1]])
                      if polygons[p[0]] is not None and polygons[p[1]] is not None
                      else np.inf) for p in pairs])
    table = np.array(rows, dtype=np.float64).reshape(len(rows), len(pairs), 2)
    return [PairTrace(str(bag), '|'.join(p), table[:, k, 0], table[:, k, 1])
            for k, p in enumerate(pairs)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('bags', nargs='+', type=Path)
    parser.add_argument('--near-contact-fit', choices=('on', 'off'), default='on')
    args = parser.parse_args()
    cv2.setNumThreads(1)
    params = TrackerParameters(near_contact_fit=args.near_contact_fit == 'on')
    traces = [t for bag in args.bags for t in replay(bag, params)]
    print(f'near_contact_fit {args.near_contact_fit}; error where the truth is '
          f'{NEAR_RANGE_PX[0]}-{NEAR_RANGE_PX[1]} px, delay per approach in frames')
    for t in traces:
        errors = t.near_errors()
        summary = (f'mean {errors.mean():+.2f} std {errors.std():.2f} '
                   f'max {np.abs(errors).max():.2f}' if len(errors) else 'no near frames')
        print(f'{t.bag}  {t.pair:14s} n {len(errors):3d}  {summary}  delays {t.delays()}')
    errors = np.concatenate([t.near_errors() for t in traces])
    delays = [d for t in traces for d in t.delays()]
    late = sum(1 for d in delays if d is None or abs(d) > 1)
    print(f'all: {len(errors)} frames, error mean {errors.mean():+.3f} std {errors.std():.3f} '
          f'rms {np.sqrt(np.mean(errors ** 2)):.3f} px; {len(delays)} approaches, '
          f'{late} more than one frame off')


if __name__ == '__main__':
    main()
