"""How long one World.step takes at 640×480 (physics + rendering), per scenario, and its parts.

    python bench/world_step.py [--rounds 3] [--json out.json]

Each scenario runs a scripted experiment through its phases (the pressures and arm
commands a supervisor would send, 1/30 s a step), ``--rounds`` times from a fresh world,
with OpenCV on one thread, after one untimed frame (the first frame also draws the noise
bank, once per seed). Per step it times:

- ``step``: ``World.step``, i.e. ``physics`` (``World.advance``: arm, bolt, contact search)
  plus ``render`` (``World.frame``: the image, the truth polygons, the state);
- ``noise``: of the render, drawing the frame's sensor noise (``Renderer.noise``);
- ``publish conversion``: the camera node's ``messages.image_message`` (frame → sensor_msgs/Image,
  into the message of the step before, as the node does), which the node adds to every
  step (not included in ``step``).

Prints median and 95th percentile in ms per scenario and the step's per phase.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import json
import statistics
import time

import cv2
from std_msgs.msg import Header

from fma_sim_camera.messages import image_message
from fma_sim_camera.world import World

DT = 1.0 / 30.0

Inputs = list[tuple[dict[str, float], float | None]]


def ramp(chambers: list[str], start: float, stop: float, step: float,
         z: float | None = 0.0) -> Inputs:
    """Pressures from ``start`` to ``stop`` (Pa) on ``chambers``, ``step`` a frame."""
    count = max(round(abs(stop - start) / step), 1)
    return [({c: start + (stop - start) * i / count for c in chambers}, z)
            for i in range(count + 1)]


def touch() -> list[tuple[str, Inputs]]:
    a = ['finger1_a']
    return [('free bending', ramp(a, 0.0, 100e3, 1000.0)),
            ('pressing on the block', ramp(a, 100e3, 165e3, 500.0)),
            ('releasing', ramp(a, 165e3, 0.0, 5000.0))]


def grasp_extract() -> list[tuple[str, Inputs]]:
    a = ['finger1_a', 'finger2_a']
    return [('closing', ramp(a, 0.0, 38e3, 400.0)),
            ('squeezing (2 contacts)', ramp(a, 38e3, 55e3, 150.0)),
            ('lifting the bolt', [({}, 0.03)] * 45),
            ('holding still', [({}, 0.03)] * 30),
            ('lowering', [({}, 0.0)] * 45),
            ('releasing', ramp(a, 55e3, 0.0, 3000.0))]


def slip() -> list[tuple[str, Inputs]]:
    a = ['finger1_a', 'finger2_a']
    return [('closing', ramp(a, 0.0, 38e3, 400.0)),
            ('gentle squeeze', ramp(a, 38e3, 50e3, 150.0)),
            ('lifting: the bolt slips', [({}, 0.03)] * 45),
            ('lowering, releasing', [({}, 0.0)] * 45 + ramp(a, 50e3, 0.0, 5000.0)),
            ('firm squeeze', ramp(a, 0.0, 90e3, 1000.0)),
            ('lifting the bolt', [({}, 0.03)] * 45)]


SCENARIOS: dict[str, Callable[[], list[tuple[str, Inputs]]]] = {
    'touch': touch, 'grasp_extract': grasp_extract, 'slip': slip}


def run(name: str, parts: bool = True) -> dict[str, dict[str, list[float]]]:
    """Times in ms of every step of one run of scenario ``name``, by phase and by part."""
    world = World.from_scenario(name)
    world.frame()  # untimed: the noise bank is drawn here, once per seed
    header = Header()
    message = None
    phases: dict[str, dict[str, list[float]]] = {}
    for phase, inputs in SCENARIOS[name]():
        times: dict[str, list[float]] = {'step': [], 'physics': [], 'render': []}
        if parts:
            times.update({'noise': [], 'publish conversion': []})
        for pressures, z in inputs:
            start = time.perf_counter()
            world.advance(DT, pressures, z)
            middle = time.perf_counter()
            frame = world.frame()
            end = time.perf_counter()
            times['step'].append(1000.0 * (end - start))
            times['physics'].append(1000.0 * (middle - start))
            times['render'].append(1000.0 * (end - middle))
            if parts:
                start = time.perf_counter()
                world.renderer.noise(world.frame_index)
                middle = time.perf_counter()
                message = image_message(frame.image, header, message)
                end = time.perf_counter()
                times['noise'].append(1000.0 * (middle - start))
                times['publish conversion'].append(1000.0 * (end - middle))
        phases[phase] = times
    return phases


def percentiles(times: list[float]) -> tuple[float, float]:
    ordered = sorted(times)
    return statistics.median(ordered), ordered[int(0.95 * (len(ordered) - 1))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rounds', type=int, default=3, help='runs of each scenario')
    parser.add_argument('--scenarios', nargs='+', default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument('--json', help='also write every figure to this file')
    args = parser.parse_args()
    cv2.setNumThreads(1)
    figures: dict[str, dict] = {}
    for name in args.scenarios:
        merged: dict[str, dict[str, list[float]]] = {}
        for _ in range(args.rounds):
            for phase, times in run(name).items():
                for part, values in times.items():
                    merged.setdefault(phase, {}).setdefault(part, []).extend(values)
        parts = list(next(iter(merged.values())))
        total = {part: [v for times in merged.values() for v in times[part]] for part in parts}
        figures[name] = {
            'steps': len(total['step']),
            'parts': {part: dict(zip(('median_ms', 'p95_ms'), percentiles(values), strict=True))
                      for part, values in total.items()},
            'phases': {phase: dict(zip(('median_ms', 'p95_ms'), percentiles(times['step']),
                                       strict=True))
                       for phase, times in merged.items()},
        }
        print(f'{name} ({len(total["step"])} steps, 640x480), ms:')
        for part, values in total.items():
            median, p95 = percentiles(values)
            print(f'  {part:32s} median {median:6.2f}   p95 {p95:6.2f}')
        print('  step, by phase:')
        for phase, times in merged.items():
            median, p95 = percentiles(times['step'])
            print(f'    {phase:30s} median {median:6.2f}   p95 {p95:6.2f}')
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(figures, stream, indent=2)


if __name__ == '__main__':
    main()
