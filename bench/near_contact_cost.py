"""What the tracker's near-contact refit (``near_contact_fit``) costs a frame.

    python bench/near_contact_cost.py [--scenario grasp_extract] [--looks realistic flat]

Two trackers, one with ``near_contact_fit`` on and one with it off, see the same frames of
the scenario's scripted experiment (open loop, as ``bench/realistic_tracking.py``), taking
turns on which goes first. Prints the median ``SnakeTracker.process`` time of each and their
difference over all frames, over the frames where a finger is closing in on an object (its
true outline 0.05-5 px away), and over those where every finger touches one (held). The
realistic look tracks by the histogram model from frame 0's truth; the flat look by the
HSV box from the scenario's colour ranges, as the demo does. OpenCV runs on one thread.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from world_step import DT, SCENARIOS

from fma_sim_camera.world import World
from grasp_common.collision import outline_distance
from grasp_vision_snakes.algorithm.colour_model import HsvRange
from grasp_vision_snakes.algorithm.tracker import ObjectSpec, SnakeTracker, TrackerParameters

CLOSING_PX = (0.05, 5.0)


def measure(scenario: str, look: str) -> dict[str, tuple[float, float, int]]:
    """Per kind of frame: (median ms on, median ms off, frames)."""
    world = World.from_scenario(scenario, 0, look=look)
    frame = world.frame()
    if look == 'flat':
        ranges = world.scenario.color_ranges()
        specs = [ObjectSpec(n, colour=HsvRange.from_list(ranges[n])) for n in world.tracked_names]
    else:
        specs = [ObjectSpec(n, polygon=frame.truth[n]) for n in world.tracked_names]
    on = SnakeTracker(specs, TrackerParameters(near_contact_fit=True))
    off = SnakeTracker(specs, TrackerParameters(near_contact_fit=False))
    fingers = [f.name for f in world.scenario.fingers]
    objects = [o.name for o in world.scenario.objects]
    times: dict[str, list[tuple[float, float]]] = {'all': [], 'closing': [], 'held': []}
    steps = [step for _, phase in SCENARIOS[scenario]() for step in phase]
    for index, (pressures, z) in enumerate([({}, 0.0), *steps]):
        if index:
            frame = world.step(DT, pressures, z)
        spent = {}
        for tracker in ((on, off) if index % 2 else (off, on)):
            start = time.perf_counter()
            tracker.process(frame.image)
            spent[tracker is on] = 1e3 * (time.perf_counter() - start)
        pair = (spent[True], spent[False])
        times['all'].append(pair)
        nearest = [min(outline_distance(frame.truth[f], frame.truth[o]) for o in objects)
                   for f in fingers]
        if any(CLOSING_PX[0] <= d < CLOSING_PX[1] for d in nearest):
            times['closing'].append(pair)
        elif all(d < CLOSING_PX[0] for d in nearest):
            times['held'].append(pair)
    return {kind: (float(np.median([t[0] for t in pairs])),
                   float(np.median([t[1] for t in pairs])), len(pairs))
            for kind, pairs in times.items() if pairs}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenario', default='grasp_extract', choices=sorted(SCENARIOS))
    parser.add_argument('--looks', nargs='+', default=['realistic', 'flat'],
                        choices=['realistic', 'flat'])
    args = parser.parse_args()
    cv2.setNumThreads(1)
    for look in args.looks:
        for kind, (on, off, count) in measure(args.scenario, look).items():
            print(f'{args.scenario} {look:9s} {kind:8s} ({count:3d} frames): on {on:6.2f} ms, '
                  f'off {off:6.2f} ms, difference of medians {on - off:+.2f} ms')


if __name__ == '__main__':
    main()
