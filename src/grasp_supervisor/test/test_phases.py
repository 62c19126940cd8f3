"""The phases as classes: the registry the Supervisor delegates to, and adding a phase to it.

A toy phase, registered for ``touch``, shows that a phase is one class: the Supervisor runs
its stages, progress, timeout and needed objects without knowing it.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from grasp_supervisor.observation import ERROR, Health
import grasp_supervisor.phases as phases_package
from grasp_supervisor.phases import (
    ACTIVE_PHASES,
    PHASE_OF_TASK,
    PHASES,
    FrameView,
    Phase,
    PhaseLogic,
    ProgressTable,
    Stage,
)
from grasp_supervisor.supervisor import Supervisor


def test_published_names_are_the_strings_they_always_were():
    assert [p.value for p in Phase] == ['idle', 'calibrate', 'touch', 'grasp', 'extract', 'done',
                                        'failed', 'aborted']
    assert {s.value for s in Stage} == {'', 'baseline', 'pulse', 'settle', 'approach', 'release',
                                        'close', 'stability', 'lift', 'hold'}
    assert Stage.SETTLE == 'settle' and f'{Stage.LIFT}' == 'lift' and not Stage.NONE


def test_every_phase_has_a_class_and_every_task_a_phase():
    assert set(PHASES) == set(Phase)
    assert all(cls.phase is phase for phase, cls in PHASES.items())
    assert set(ACTIVE_PHASES) == {Phase.CALIBRATE, Phase.TOUCH, Phase.GRASP, Phase.EXTRACT}
    assert PHASE_OF_TASK == {'calibrate': Phase.CALIBRATE, 'touch': Phase.TOUCH,
                             'grasp': Phase.GRASP, 'extract': Phase.EXTRACT}
    commanding = {p for p, cls in PHASES.items() if cls.commanding}
    assert commanding == ACTIVE_PHASES | {Phase.DONE}
    for cls in PHASES.values():
        if cls.active:
            assert cls.first_stage in cls.progress_table.weights


def test_a_progress_table_stays_within_its_phase():
    table = ProgressTable({Stage.CLOSE: (0.0, 0.8), Stage.SETTLE: (0.8, 0.2)})
    assert table.at(Stage.CLOSE, 0.5) == pytest.approx(0.4)
    assert table.at(Stage.SETTLE, 1.0) == pytest.approx(1.0)
    assert table.at(Stage.CLOSE, 0.015, 0.03) == 0.8 * 0.015 / 0.03
    with pytest.raises(ValueError, match='settle'):
        ProgressTable({Stage.SETTLE: (0.8, 0.3)})


ROS_MODULES = ('rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'diagnostic_msgs',
               'std_srvs', 'builtin_interfaces', 'rcl_interfaces')


def test_the_phases_package_imports_no_ros():
    """test_purity looks at the package's top level only; the phases live one level down."""
    package = Path(phases_package.__file__).parent
    modules = sorted(package.glob('*.py'))
    assert len(modules) >= 8
    for path in modules:
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            ros = {n.split('.')[0] for n in names} & set(ROS_MODULES)
            assert not ros, f'{path.name} imports {ros}'


# ----------------------------------------------------------------- a toy phase


PULSE_FRAMES, SETTLE_FRAMES, TOY_PA = 3, 2, 1500.0


class PressPhase(PhaseLogic):
    """Toy: press the touch finger's chambers for a few frames, vent, settle, hand over."""

    phase = Phase.TOUCH
    task = 'touch'
    active = True
    commanding = True
    first_stage = Stage.PULSE
    progress_table = ProgressTable({Stage.PULSE: (0.0, 0.6), Stage.SETTLE: (0.6, 0.4)})
    timeout = 10.0

    def enter(self, stage: Stage | None = None) -> None:
        self.frames = 0
        super().enter(stage)

    def timeout_s(self) -> float:
        return self.timeout

    def needed_objects(self) -> tuple[str, ...]:
        return (self.sup.config.touch.finger,)

    def step(self, frame: FrameView, dt: float) -> None:
        sup = self.sup
        chambers = sup.choices[('touch', sup.config.touch.finger)].chambers
        self.frames += 1
        if sup.stage is Stage.PULSE:
            sup.set_pressure(chambers, TOY_PA)
            sup.progress = self.progress(self.frames, PULSE_FRAMES)
            if self.frames == PULSE_FRAMES:
                self.frames = 0
                sup.clear_setpoints()
                sup.set_stage(Stage.SETTLE)
        else:
            sup.progress = self.progress(self.frames, SETTLE_FRAMES)
            if self.frames == SETTLE_FRAMES:
                sup.advance('pressed')


def _toy_supervisor(world_kit, toy: type[PhaseLogic] = PressPhase, **overrides) -> Supervisor:
    config = world_kit.make_supervisor(tasks=['touch'], **overrides).config
    return Supervisor(config, phases={**PHASES, Phase.TOUCH: toy})


def test_a_registered_phase_is_run_by_the_supervisor(world_kit):
    sup = _toy_supervisor(world_kit)
    commands = world_kit.run(sup, world_kit.touch_world())
    assert world_kit.phases_of(commands) == ['touch', 'done']
    touch = [c for c in commands[1:] if c.phase is Phase.TOUCH]
    assert [c.stage for c in touch] == ['pulse', 'pulse', 'settle', 'settle']
    assert [c.progress for c in touch] == pytest.approx([0.2, 0.4, 0.6, 0.8])
    assert [c.setpoints[0] for c in touch] == [TOY_PA, TOY_PA, 0.0, 0.0]
    last = commands[-1]
    assert last.phase is Phase.DONE and last.progress == 1.0 and not last.vent
    assert sup.reason == 'pressed'


def test_a_registered_phase_brings_its_own_needed_objects(world_kit):
    sup = _toy_supervisor(world_kit)
    sup.start(0.0, 0)
    assert sup.needed_objects() == ('finger1',)
    sup.update_health({'block': Health(ERROR, 'gone')})
    assert sup.tick(0.1) is None  # the toy does not need the block
    sup.update_health({'finger1': Health(ERROR, 'gone')})
    command = sup.tick(0.2)
    assert command.phase is Phase.FAILED and "touch: snake 'finger1' lost" in command.reason
    assert command.vent and not np.any(command.setpoints)


def test_a_registered_phase_brings_its_own_timeout(world_kit):
    class QuickPress(PressPhase):
        timeout = 0.5

    sup = _toy_supervisor(world_kit, QuickPress, vision_timeout_s=5.0)
    sup.start(0.0, 0)
    assert sup.tick(0.4) is None
    command = sup.tick(0.6)
    assert command.phase is Phase.FAILED and command.vent
    assert 'touch timed out after 0.5 s (stage pulse;' in command.reason
