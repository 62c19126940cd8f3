"""A small synthetic world for the phase-logic tests, and helpers to script a run.

The world is deliberately independent of the package's geometry code: fingers and objects
are axis-aligned rectangles, distances are computed analytically. Each finger moves by
``Σ gain_c · p_c`` (px per Pa, one 2-vector per chamber) and stops at an obstacle (it never
passes through); the pressure it has beyond what reaching the obstacle took is its grip.
The bolt rises with the arm only while both fingers grip it with at least ``hold_pa``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import math

import numpy as np
import pytest

from grasp_common.chambers import CHAMBER_INDEX, CHAMBER_NAMES
from grasp_common.contact_pairs import pair_key
from grasp_supervisor.observation import OK, Contact, Health, Observation
from grasp_supervisor.parameters import build_config
from grasp_supervisor.phases import Command, Phase
from grasp_supervisor.supervisor import Supervisor

FRAME_S = 1.0 / 30.0
FRAME_NS = 33_333_333
STAMP0_NS = 1_700_000_000_000_000_000


def rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    return np.array([x0, y0, x1, y1], dtype=float)


def shifted(box: np.ndarray, offset) -> np.ndarray:
    return box + np.array([offset[0], offset[1], offset[0], offset[1]])


def separation(a: np.ndarray, b: np.ndarray) -> float:
    """Largest separating gap along x or y: > 0 apart, <= 0 overlapping."""
    return max(a[0] - b[2], b[0] - a[2], a[1] - b[3], b[1] - a[3])


def gap(a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance between two boxes, 0 when touching or overlapping."""
    dx = max(a[0] - b[2], b[0] - a[2], 0.0)
    dy = max(a[1] - b[3], b[1] - a[3], 0.0)
    return math.hypot(dx, dy)


def outline(box: np.ndarray, per_side: int = 4) -> np.ndarray:
    """A box as a snake would see it: points along its four sides, clockwise on screen."""
    x0, y0, x1, y1 = box
    t = np.linspace(0.0, 1.0, per_side, endpoint=False)
    top = np.stack([x0 + t * (x1 - x0), np.full_like(t, y0)], axis=1)
    right = np.stack([np.full_like(t, x1), y0 + t * (y1 - y0)], axis=1)
    bottom = np.stack([x1 - t * (x1 - x0), np.full_like(t, y1)], axis=1)
    left = np.stack([np.full_like(t, x0), y1 - t * (y1 - y0)], axis=1)
    return np.concatenate([top, right, bottom, left])


@dataclass
class World:
    """Fingers and objects; ``apply`` takes a command, ``observe`` renders one frame."""

    fingers: dict[str, np.ndarray]  # rest boxes
    objects: dict[str, np.ndarray]  # rest boxes
    gains: dict[str, np.ndarray]  # px/Pa per chamber
    free_object: str | None = None  # rises with the fingers when gripped
    hold_pa: float = 0.0
    px_per_m: float = 2000.0
    tau_s: float = 0.0  # pressure lag
    pressures: np.ndarray = field(default_factory=lambda: np.zeros(len(CHAMBER_NAMES)))
    setpoints: np.ndarray = field(default_factory=lambda: np.zeros(len(CHAMBER_NAMES)))
    z_m: float = 0.0
    frame: int = 0
    vents: int = 0
    commands: list[Command] = field(default_factory=list)

    def apply(self, command: Command | None) -> None:
        if command is None:
            return
        self.commands.append(command)
        if command.setpoints is not None:
            self.setpoints = np.array(command.setpoints, dtype=float)
        if command.z_m is not None:
            self.z_m = command.z_m
        if command.vent:
            self.vents += 1
            self.setpoints = np.zeros(len(CHAMBER_NAMES))
            self.pressures = np.zeros(len(CHAMBER_NAMES))

    def _advance_pressures(self) -> None:
        if self.tau_s <= 0:
            self.pressures = self.setpoints.copy()
        else:
            alpha = 1.0 - math.exp(-FRAME_S / self.tau_s)
            self.pressures += (self.setpoints - self.pressures) * alpha

    def _finger_offset(self, finger: str) -> tuple[np.ndarray, float]:
        offset = np.zeros(2)
        top = 0.0
        for suffix in 'abc':
            chamber = f'{finger}_{suffix}'
            p = self.pressures[CHAMBER_INDEX[chamber]]
            offset += self.gains.get(chamber, np.zeros(2)) * p
            top = max(top, p)
        return offset, top

    def _place(self, bolt_lift: float) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray],
                                                  dict[str, float]]:
        """Boxes of everything, and each finger's grip (Pa beyond reaching an obstacle)."""
        arm = np.array([0.0, -self.z_m * self.px_per_m])
        objects = {}
        for name, box in self.objects.items():
            lift = bolt_lift if name == self.free_object else 0.0
            objects[name] = shifted(box, (0.0, -lift))
        fingers, grip = {}, {}
        for finger, box in self.fingers.items():
            base = shifted(box, arm)
            offset, top = self._finger_offset(finger)
            t = 1.0
            for obstacle in objects.values():
                if separation(shifted(base, offset * t), obstacle) < 0:
                    lo, hi = 0.0, t
                    for _ in range(40):
                        mid = 0.5 * (lo + hi)
                        if separation(shifted(base, offset * mid), obstacle) >= 0:
                            lo = mid
                        else:
                            hi = mid
                    t = lo
            fingers[finger] = shifted(base, offset * t)
            grip[finger] = (1.0 - t) * top if t < 1.0 else 0.0
        return fingers, objects, grip

    def boxes(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        lift = self.z_m * self.px_per_m
        fingers, objects, grip = self._place(lift)
        if self.free_object is not None:
            touching = [f for f in fingers
                        if gap(fingers[f], objects[self.free_object]) < 0.5]
            held = len(touching) >= 2 and min(grip[f] for f in touching) >= self.hold_pa
            if not held and lift > 0:
                fingers, objects, grip = self._place(0.0)
        return fingers, objects

    def observe(self, now: float | None = None, *, statuses=None, driver_fault=None,
                hide: tuple[str, ...] = (), contacts: bool = True) -> Observation:
        self._advance_pressures()
        fingers, objects = self.boxes()
        everything = {**fingers, **objects}
        snakes = {n: outline(b) for n, b in everything.items() if n not in hide}
        pairs = {}
        if contacts:
            for f in fingers:
                for o in objects:
                    pairs[pair_key(f, o)] = Contact(gap(fingers[f], objects[o]))
        obs = Observation(
            now=self.frame * FRAME_S if now is None else now,
            stamp_ns=STAMP0_NS + self.frame * FRAME_NS,
            snakes=snakes,
            contacts=pairs,
            statuses=statuses if statuses is not None else {n: Health(OK) for n in everything},
            pressures={c: float(p) for c, p in zip(CHAMBER_NAMES, self.pressures, strict=True)},
            driver_fault=driver_fault,
        )
        self.frame += 1
        return obs


def touch_world(gains: dict[str, tuple[float, float]] | None = None, gap_px: float = 20.0,
                **kwargs) -> World:
    """Section V: finger1 below a block; by default chamber a lifts it 1 px per kPa."""
    gains = gains or {'finger1_a': (0.0, -1e-3), 'finger1_b': (0.87e-3, 0.5e-3),
                      'finger1_c': (-0.87e-3, 0.5e-3)}
    return World(
        fingers={'finger1': rect(300, 200, 320, 260)},
        objects={'block': rect(280, 140, 340, 200 - gap_px)},
        gains={c: np.array(g) for c, g in gains.items()},
        **kwargs,
    )


def grasp_world(hold_pa: float = 2000.0, gap_px: float = 15.0, **kwargs) -> World:
    """Section VI: finger1 left and finger2 right of a bolt; chamber a closes each finger."""
    gains = {
        'finger1_a': (1e-3, 0.0), 'finger1_b': (-0.5e-3, -0.87e-3),
        'finger1_c': (-0.5e-3, 0.87e-3),
        'finger2_a': (-1e-3, 0.0), 'finger2_b': (0.5e-3, -0.87e-3),
        'finger2_c': (0.5e-3, 0.87e-3),
    }
    bolt = rect(300, 200, 330, 300)
    return World(
        fingers={'finger1': rect(300 - gap_px - 12, 180, 300 - gap_px, 260),
                 'finger2': rect(330 + gap_px, 180, 330 + gap_px + 12, 260)},
        objects={'bolt': bolt},
        gains={c: np.array(g) for c, g in gains.items()},
        free_object='bolt',
        hold_pa=hold_pa,
        **kwargs,
    )


FAST = {
    'calibration.pulse_pa': 5000.0,
    'calibration.pulse_s': 0.2,
    'calibration.settle_s': 0.2,
    'grasp.settle_s': 0.2,
    'grasp.release_s': 0.3,
    'extract.hold_s': 0.3,
}


def make_supervisor(**overrides) -> Supervisor:
    values = {**FAST, **{k.replace('__', '.'): v for k, v in overrides.items()}}
    config = build_config(values)
    assert config.errors() == [], config.errors()
    return Supervisor(config)


Hook = Callable[[Supervisor, World, Observation], Observation | None]


def run(supervisor: Supervisor, world: World, max_frames: int = 3000,
        hook: Hook | None = None, start: bool = True) -> list[Command]:
    """Step frames until the run ends; ``hook`` may replace an observation or act (abort)."""
    commands = []
    if start:
        ok, message, command = supervisor.start(0.0, STAMP0_NS)
        assert ok, message
        world.apply(command)
        commands.append(command)
    for _ in range(max_frames):
        obs = world.observe()
        if hook is not None:
            obs = hook(supervisor, world, obs) or obs
            if not supervisor.running and supervisor.phase is not Phase.DONE:
                break
        command = supervisor.step(obs)
        world.apply(command)
        commands.append(command)
        if not supervisor.running:
            break
    return commands


def phases_of(commands: list[Command]) -> list[str]:
    return [t.phase.value for c in commands for t in c.transitions]


@pytest.fixture
def world_kit():
    """The helpers above, for tests (test modules cannot import each other here)."""

    class Kit:
        pass

    kit = Kit()
    for name, value in dict(
        World=World, touch_world=touch_world, grasp_world=grasp_world,
        make_supervisor=make_supervisor, run=run, phases_of=phases_of, rect=rect, gap=gap,
        outline=outline, FRAME_S=FRAME_S, FRAME_NS=FRAME_NS, STAMP0_NS=STAMP0_NS,
    ).items():
        setattr(kit, name, value)
    return kit
