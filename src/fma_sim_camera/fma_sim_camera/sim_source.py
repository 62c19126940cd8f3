"""The simulator as a frame source: the :class:`~fma_sim_camera.world.World`, one step a tick.

Simulated time is frame count / ``framerate``, so a run is deterministic whatever the wall
clock does. Pressures and the arm's Z command come in from another thread than the ticks
(the node's subscriptions, a parameter change from a test), hence the lock. Every frame
carries the camera's exact projection and the true outline of every part.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
import threading

from fma_sim_camera.camera_calibration import CameraCalibration
from fma_sim_camera.frame_source import (
    EventSink,
    FrameSink,
    SourceEvent,
    SourceFrame,
    SourceStatus,
)
from fma_sim_camera.scenario import ScenarioError
from fma_sim_camera.world import World


def load_world(scenario: str | Path, seed: int, image_size: tuple[int, int],
               look: str = '') -> World:
    """The world of a scenario (name or path), seed and look ('' = the scenario's);
    raises ScenarioError or ValueError."""
    return World.from_scenario(scenario, seed, image_size, look or None)


class SimSource:
    kind = 'sim'
    paced = True

    def __init__(self, scenario: str | Path, seed: int, image_size: tuple[int, int],
                 framerate: float, look: str = '') -> None:
        self.framerate = framerate  # steps per second: each tick advances 1 / framerate
        self._lock = threading.Lock()
        self._world: World | None = None
        self._problem = ''
        self._pressures: dict[str, float] = {}  # kept across world changes, as the driver's
        self._z_target = 0.0
        self._deliver: FrameSink | None = None
        self._report: EventSink | None = None
        try:
            self._world = load_world(scenario, seed, image_size, look)
        except (ScenarioError, ValueError) as error:
            self._problem = f'{error}; no frames until `scenario` names a valid scenario'

    # ------------------------------------------------------------------ FrameSource
    def start(self, deliver: FrameSink, report: EventSink) -> None:
        self._deliver, self._report = deliver, report
        if self._world is None:
            report(SourceEvent('error', self._problem))
        else:
            report(SourceEvent('info', f'simulating {self.label()} at {self.framerate:g} Hz'))

    def tick(self) -> None:
        with self._lock:
            world = self._world
            if world is None or self._deliver is None:
                return
            frame = world.step(1.0 / self.framerate, self._pressures, self._z_target)
        height, width = frame.image.shape[:2]
        calibration = CameraCalibration.pinhole(world.camera_matrix(), width, height)
        self._deliver(SourceFrame(frame.image, calibration, truth=frame.truth))

    def status(self) -> SourceStatus:
        with self._lock:
            world = self._world
            state = world.state() if world is not None else None
        if world is None or state is None:
            return SourceStatus(problem=self._problem)
        values: dict[str, object] = {
            'scenario': world.scenario.name, 'seed': world.scenario.seed,
            'look': world.scenario.look,
            'sim_time': f'{state.time:.3f}', 'arm_z': f'{state.arm_z:.4f}',
            'arm_blocked': state.arm_blocked}
        for name, finger in state.fingers.items():
            contact = finger.contact
            values[f'{name}.contact'] = contact.obstacle or ''
            values[f'{name}.force_n'] = f'{contact.force:.3f}'
        for name, obj in state.free_objects.items():
            values[f'{name}.y'] = f'{obj.center_y:.4f}'
            values[f'{name}.held'] = obj.held
        return SourceStatus(problem=self._problem, values=values)

    def stop(self) -> None:
        self._deliver = None

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ the simulation
    @property
    def tracked_names(self) -> tuple[str, ...]:
        """The parts whose true outline every frame carries."""
        world = self._world
        return world.tracked_names if world is not None else ()

    def label(self) -> str:
        """``scenario <name> (variant <seed>), <look> look, <w>x<h>`` for the log."""
        world = self._world
        if world is None:
            return 'no scenario'
        seed = world.scenario.seed
        variant = f' (variant {seed})' if seed else ''
        size = f'{world.projection.width}x{world.projection.height}'
        return f'scenario {world.scenario.name}{variant}, {world.scenario.look} look, {size}'

    def use_world(self, world: World) -> None:
        """Simulate ``world`` from now on (a new scenario or seed), the Z command back to 0."""
        with self._lock:
            self._world = world
            self._problem = ''
            self._z_target = 0.0

    def set_pressures(self, pressures: Mapping[str, float]) -> None:
        """Measured chamber pressures (Pa) by name; chambers not named keep theirs."""
        with self._lock:
            self._pressures.update(pressures)

    def set_z_target(self, z: float) -> None:
        with self._lock:
            self._z_target = float(z)

    def reset(self) -> tuple[bool, str]:
        """The world back to its start (objects, arm, time) and the Z command to 0."""
        with self._lock:
            if self._world is None:
                return False, self._problem or 'no world'
            self._world.reset()
            self._z_target = 0.0
        return True, 'world back at its start'
