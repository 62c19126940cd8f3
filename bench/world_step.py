"""How long one World.step takes at 640×480 (physics + rendering), per scenario, and its parts.

    python bench/world_step.py [--rounds 3] [--look flat|realistic|both] [--json out.json]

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

In the realistic look the render is also split into its stages (each a median over the
steps): ``shadows`` (the light both groups' shadows leave), ``geometry`` (coverage, normals
and texture of the parts that moved, in one batch per group), each part's shading and
compositing (``part <name>``: light, motion smear, blending; the shading is kept while the
part and the light stay put), ``lens`` (defocus of the window), ``sensor`` (exposure, shot
and read noise, rounding to 8 bits for the whole frame), ``window bookkeeping`` (the
window's copy of the base, the shadows' darkening, the vignetting, each part's box and
smear) and ``rest`` (the last frame's window put back where this one does not draw, the
window's noise σ, the frame's noise, auto-exposure). The issue's target is the realistic
render within 8 ms median on one core.

Prints median and 95th percentile in ms per scenario and the step's per phase.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from collections.abc import Callable
import json
import statistics
import time

import cv2
from std_msgs.msg import Header

from fma_sim_camera.messages import image_message
from fma_sim_camera.realistic import renderer as realistic_renderer
from fma_sim_camera.realistic import sensor as realistic_sensor
from fma_sim_camera.render import Renderer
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


class StageClock:
    """Time spent in some functions of the realistic renderer, by stage, for one frame."""

    def __init__(self) -> None:
        self.spent: dict[str, float] = defaultdict(float)
        self._undo: list[Callable[[], None]] = []

    def wrap(self, owner: object, attribute: str, label: Callable[..., str]) -> None:
        original = getattr(owner, attribute)

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.spent[label(*args)] += 1000.0 * (time.perf_counter() - start)

        setattr(owner, attribute, timed)
        self._undo.append(lambda: setattr(owner, attribute, original))

    def restore(self) -> None:
        for undo in reversed(self._undo):
            undo()
        self._undo.clear()

    def take(self) -> dict[str, float]:
        spent, self.spent = dict(self.spent), defaultdict(float)
        return spent


def stage_clock() -> StageClock:
    clock = StageClock()
    cls = realistic_renderer.RealisticRenderer
    clock.wrap(cls, '_draw', lambda self, region, part, *rest: f'part {part.name}')
    clock.wrap(cls, '_geometries', lambda *args: 'geometry')
    clock.wrap(cls, '_render_window', lambda *args: 'window')
    clock.wrap(realistic_renderer, 'shadow_light', lambda *args: 'shadows')
    clock.wrap(realistic_sensor, 'defocus', lambda *args: 'lens')
    clock.wrap(realistic_sensor, 'sensor_output', lambda *args: 'sensor')
    return clock


def run(name: str, parts: bool = True, look: str = 'flat') -> dict[str, dict[str, list[float]]]:
    """Times in ms of every step of one run of scenario ``name``, by phase and by part."""
    world = World.from_scenario(name, look=look)
    realistic = isinstance(world.renderer, realistic_renderer.RealisticRenderer)
    world.frame()  # untimed: the noise bank is drawn here, once per seed
    phases: dict[str, dict[str, list[float]]] = {}
    clock = stage_clock() if realistic and parts else None
    try:
        for phase, inputs in SCENARIOS[name]():
            phases[phase] = _run_phase(world, inputs, parts, clock)
    finally:
        if clock is not None:
            clock.restore()
    return phases


def _run_phase(world: World, inputs: Inputs, parts: bool,
               clock: StageClock | None) -> dict[str, list[float]]:
    header = Header()
    message = None
    times: dict[str, list[float]] = defaultdict(list)
    for key in ('step', 'physics', 'render'):
        times[key] = []
    for pressures, z in inputs:
        start = time.perf_counter()
        world.advance(DT, pressures, z)
        middle = time.perf_counter()
        frame = world.frame()
        end = time.perf_counter()
        times['step'].append(1000.0 * (end - start))
        times['physics'].append(1000.0 * (middle - start))
        times['render'].append(1000.0 * (end - middle))
        if clock is not None:
            spent = clock.take()
            window = spent.pop('window', 0.0)
            inside = sum(v for k, v in spent.items() if k.startswith('part ')) + \
                spent.get('shadows', 0.0) + spent.get('lens', 0.0) + spent.get('geometry', 0.0)
            spent['window bookkeeping'] = max(window - inside, 0.0)
            spent['rest'] = 1000.0 * (end - middle) - spent.get('sensor', 0.0) - window
            for key, value in spent.items():
                times[f'render: {key}'].append(value)
        if parts:
            if isinstance(world.renderer, Renderer):
                start = time.perf_counter()
                world.renderer.noise(world.frame_index)
                times['noise'].append(1000.0 * (time.perf_counter() - start))
            start = time.perf_counter()
            message = image_message(frame.image, header, message)
            times['publish conversion'].append(1000.0 * (time.perf_counter() - start))
    return dict(times)


def percentiles(times: list[float]) -> tuple[float, float]:
    ordered = sorted(times)
    return statistics.median(ordered), ordered[int(0.95 * (len(ordered) - 1))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rounds', type=int, default=3, help='runs of each scenario')
    parser.add_argument('--scenarios', nargs='+', default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument('--look', default='flat', choices=('flat', 'realistic', 'both'),
                        help="the simulated camera's look (both: each in turn)")
    parser.add_argument('--json', help='also write every figure to this file')
    args = parser.parse_args()
    cv2.setNumThreads(1)
    figures: dict[str, dict] = {}
    looks = ('flat', 'realistic') if args.look == 'both' else (args.look,)
    for name, look in ((n, look) for look in looks for n in args.scenarios):
        merged: dict[str, dict[str, list[float]]] = {}
        for _ in range(args.rounds):
            for phase, times in run(name, look=look).items():
                for part, values in times.items():
                    merged.setdefault(phase, {}).setdefault(part, []).extend(values)
        parts = list(dict.fromkeys(p for times in merged.values() for p in times))
        total = {part: [v for times in merged.values() for v in times.get(part, [])]
                 for part in parts}
        key = name if look == 'flat' else f'{name} ({look})'
        figures[key] = {
            'steps': len(total['step']),
            'parts': {part: dict(zip(('median_ms', 'p95_ms'), percentiles(values), strict=True))
                      for part, values in total.items()},
            'phases': {phase: dict(zip(('median_ms', 'p95_ms'), percentiles(times['step']),
                                       strict=True))
                       for phase, times in merged.items()},
        }
        print(f'{name}, {look} look ({len(total["step"])} steps, 640x480), ms:')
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
