"""The phase logic: calibrate, touch, grasp, extract, driven by what the camera sees.

A plain state machine (no rclpy): :meth:`Supervisor.step` takes one frame's
:class:`Observation` and returns the :class:`Command` it causes; :meth:`Supervisor.tick`
checks timeouts and health between frames; :meth:`start` and :meth:`abort` are the user's.
Time is always an input (``Observation.now`` or an explicit ``now``), so every transition is
reproducible from a scripted table of observations.

What each phase does is in :mod:`grasp_supervisor.phases`, one class per phase; the
Supervisor keeps what the phases share (configuration, health, set-points, arm height,
attempt, stage, transitions), runs the safety checks that hold in every phase and turns the
state into Commands. It never asks which phase is current: it asks the current phase object.

Safety first: a timeout, a lost snake (tracker status ERROR), a driver fault, stalled
vision (no complete frame; the reason names the inputs that went quiet, from
:class:`~grasp_supervisor.inputs.InputWatch`) or an abort all end the run with zero
set-points and a vent request.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from grasp_common.chambers import CHAMBER_INDEX, CHAMBER_NAMES, finger_of
from grasp_common.stamps import ns_to_sec_nanosec
from grasp_supervisor.calibration import ChamberChoice
from grasp_supervisor.config import SupervisorConfig
from grasp_supervisor.inputs import InputWatch
from grasp_supervisor.observation import ERROR, OK, WARN, Health, Observation
from grasp_supervisor.phases import (
    PHASES,
    Command,
    FrameView,
    Phase,
    PhaseLogic,
    Stage,
    Transition,
)


class Supervisor:
    """The state machine. Not thread-safe: the node calls it from one executor thread.

    ``phases`` maps each phase to the class that runs it (default
    :data:`grasp_supervisor.phases.PHASES`); a task in ``config.tasks`` runs the phase whose
    class names it.
    """

    def __init__(self, config: SupervisorConfig,
                 phases: Mapping[Phase, type[PhaseLogic]] = PHASES) -> None:
        self.config = config
        self._phases = dict(phases)
        self._phase_of_task = {cls.task: phase for phase, cls in self._phases.items()
                               if cls.task is not None}
        self.phase = Phase.IDLE
        self.current: PhaseLogic = self._phases[Phase.IDLE](self)
        self.stage = Stage.NONE
        self.attempt = 0
        self.progress = 0.0
        self.reason = 'waiting for start'
        self.degraded_frames = 0
        self.choices: dict[tuple[str, str], ChamberChoice] = {}
        self.setpoints = np.zeros(len(CHAMBER_NAMES))
        self.z_m = 0.0
        self.z_active = False  # whether z is commanded (from extract on, until an end)
        self._tasks: tuple[str, ...] = ()
        self._task_index = -1
        self._now = 0.0
        self._stamp_ns = 0
        self._phase_started = 0.0
        self._stage_started = 0.0
        self._last_frame_now: float | None = None
        self._last_frame_stamp_ns: int | None = None
        self.inputs = InputWatch()  # the node says when each input was heard
        self._last_step_now: float | None = None
        self._statuses: dict[str, Health] = {}
        self._driver_fault: str | None = None
        self._pressures: Mapping[str, float] | None = None
        self._transitions: list[Transition] = []
        self._vent = False
        self._last_distances: dict[str, float] = {}

    # ----------------------------------------------------------------- the public interface

    @property
    def running(self) -> bool:
        return self.current.active

    @property
    def commanding(self) -> bool:
        """Whether set-points are being held (an active phase, or done and holding)."""
        return self.current.commanding

    @property
    def task(self) -> str:
        return self._tasks[self._task_index] if 0 <= self._task_index < len(self._tasks) else ''

    def needed_objects(self) -> tuple[str, ...]:
        """Snakes the current phase cannot do without."""
        return self.current.needed_objects()

    def update_health(self, statuses: Mapping[str, Health] | None = None,
                      driver_fault: str | None = None) -> None:
        """Latest tracker statuses and driver fault (``None``: no fault), between frames."""
        if statuses is not None:
            self._statuses = dict(statuses)
        self._driver_fault = driver_fault

    def start(self, now: float, stamp_ns: int | None = None) -> tuple[bool, str, Command]:
        """Begin the configured tasks; refused while running or when something is wrong."""
        self._begin_step(now, stamp_ns)
        refusal = self._start_refusal()
        if refusal:
            return False, refusal, self._emit()
        self._reset_run()
        self.advance(f'started: {" → ".join(self._tasks)}')
        return True, self.reason, self._emit()

    def abort(self, now: float, stamp_ns: int | None = None,
              reason: str = 'abort requested') -> Command:
        """Vent and stop, whatever the phase."""
        self._begin_step(now, stamp_ns)
        self.end(Phase.ABORTED, reason)
        return self._emit()

    def tick(self, now: float, stamp_ns: int | None = None) -> Command | None:
        """Timeouts, health and vision stalls between frames; a command only on a transition."""
        self._begin_step(now, stamp_ns)
        self._check_safety()
        return self._emit() if self._transitions else None

    def step(self, obs: Observation) -> Command:
        """One camera frame: advance the current phase and say what to command."""
        self._begin_step(obs.now, obs.stamp_ns)
        self._statuses = dict(obs.statuses)
        self._driver_fault = obs.driver_fault
        if obs.pressures is not None:
            self._pressures = obs.pressures
        dt = 0.0 if self._last_step_now is None else max(0.0, obs.now - self._last_step_now)
        self._last_step_now = obs.now
        if self.running:
            self._last_frame_now = obs.now
            self._last_frame_stamp_ns = obs.stamp_ns
            if not self._check_safety():
                if self._usable(obs):
                    self.current.step(FrameView(obs), dt)
                else:
                    self.degraded_frames += 1
        return self._emit()

    def snapshot(self) -> dict[str, str]:
        """Everything worth showing on ``/supervisor/status``, as strings."""
        return {
            'phase': self.phase.value,
            'stage': self.stage.value,
            'progress': f'{self.progress:.3f}',
            'attempt': str(self.attempt),
            'max_attempts': str(self.config.grasp.max_attempts),
            'task': self.task,
            'tasks': ' '.join(self._tasks or self.config.tasks),
            'reason': self.reason,
            'chambers': '; '.join(c.describe() for c in self.choices.values()),
            'setpoints_pa': ' '.join(f'{p:.0f}' for p in self.setpoints),
            'z_m': f'{self.z_m:.4f}',
            'degraded_frames': str(self.degraded_frames),
            'distances_px': ' '.join(f'{k}={v:.2f}' for k, v in self._last_distances.items()),
        }

    # ----------------------------------------------------------------- what the phases use

    @property
    def pressures(self) -> Mapping[str, float] | None:
        """The latest measured pressures by chamber, or None before the first."""
        return self._pressures

    def finger_targets(self) -> list[tuple[str, str, str]]:
        """(task, finger, target) of every finger the configured tasks move."""
        cfg = self.config
        pairs = []
        if 'touch' in self._tasks:
            pairs.append(('touch', cfg.touch.finger, cfg.touch.target))
        if 'grasp' in self._tasks:
            pairs += [('grasp', f, cfg.grasp.target) for f in cfg.grasp.fingers]
        return pairs

    def set_stage(self, stage: Stage) -> None:
        self.stage = stage
        self._stage_started = self._now

    def elapsed_in_stage(self) -> float:
        return self._now - self._stage_started

    def set_pressure(self, chambers: tuple[str, ...], pressure: float) -> None:
        """Set-point of ``chambers``, clipped to 0..``max_pressure_pa``."""
        pressure = float(np.clip(pressure, 0.0, self.config.max_pressure_pa))
        for chamber in chambers:
            self.setpoints[CHAMBER_INDEX[chamber]] = pressure

    def clear_setpoints(self) -> None:
        self.setpoints = np.zeros(len(CHAMBER_NAMES))

    def note_distance(self, a: str, b: str, distance: float) -> None:
        """Remembered for the status and for a timeout's reason."""
        self._last_distances[f'{a}|{b}'] = distance

    def advance(self, reason: str) -> None:
        """The current task is done: enter the next one, or ``done``."""
        self._task_index += 1
        if self._task_index >= len(self._tasks):
            self.progress = 1.0
            self._transition(Phase.DONE, reason)
            return
        self.progress = 0.0
        self._transition(self._phase_of_task[self._tasks[self._task_index]], reason)

    def end(self, phase: Phase, reason: str) -> None:
        """Failed or aborted: zero every set-point, ask for a vent, stop commanding z."""
        self.clear_setpoints()
        self._vent = True
        self.z_active = False
        self._transition(phase, reason)

    def retry(self, reason: str) -> None:
        """The grasp did not hold: release and try again with a larger margin, or give up."""
        cfg = self.config.grasp
        if self.attempt >= cfg.max_attempts:
            self.end(Phase.FAILED, f'{reason}; giving up after {self.attempt} of '
                                   f'{cfg.max_attempts} attempts')
            return
        self.attempt += 1
        self._task_index = self._tasks.index('grasp')
        self.clear_setpoints()
        self._vent = True
        self._transition(Phase.GRASP, f'{reason}; releasing for attempt {self.attempt} of '
                                      f'{cfg.max_attempts} with margin '
                                      f'{cfg.margin_for(self.attempt):.0%}',
                         stage=Stage.RELEASE)

    # ----------------------------------------------------------------- bookkeeping

    def _begin_step(self, now: float, stamp_ns: int | None) -> None:
        self._now = float(now)
        if stamp_ns is not None:
            self._stamp_ns = int(stamp_ns)

    def _start_refusal(self) -> str:
        if self.running:
            return f'already running ({self.phase.value}); abort first'
        errors = self.config.errors()
        if errors:
            return 'invalid configuration: ' + '; '.join(errors)
        if self._driver_fault:
            return f'driver fault: {self._driver_fault}'
        lost = [n for n in self.config.objects()
                if self._statuses.get(n, Health(OK)).level == ERROR]
        if lost:
            return f'snake(s) lost: {", ".join(lost)}'
        return ''

    def _reset_run(self) -> None:
        cfg = self.config
        self._tasks = tuple(cfg.tasks)
        self._task_index = -1
        self.attempt = 1
        self.progress = 0.0
        self.degraded_frames = 0
        self.clear_setpoints()
        self.z_m = 0.0
        self.z_active = False
        self._last_frame_now = self._now
        self._last_frame_stamp_ns = None
        self._last_distances = {}
        self.choices = {}
        for task, finger, target in self.finger_targets():
            chambers = cfg.touch.chambers if task == 'touch' else cfg.grasp.chambers
            own = tuple(c for c in chambers if finger_of(c) == finger)
            self.choices[(task, finger)] = ChamberChoice(finger, target, own, 'configured')

    def _transition(self, phase: Phase, reason: str, stage: Stage | None = None) -> None:
        """Hand over to a new object of ``phase``'s class and enter it (in ``stage``)."""
        self.phase = phase
        self.current = self._phases[phase](self)
        self.reason = reason
        self._phase_started = self._now
        self.set_stage(Stage.NONE)
        self._transitions.append(Transition(phase, reason))
        self.current.enter(stage)

    def _emit(self) -> Command:
        commanding = self.commanding or self._vent
        command = Command(
            stamp_ns=self._stamp_ns,
            phase=self.phase,
            stage=self.stage,
            progress=float(np.clip(self.progress, 0.0, 1.0)),
            attempt=self.attempt,
            reason=self.reason,
            setpoints=self.setpoints.copy() if commanding else None,
            z_m=self.z_m if self.z_active and self.commanding else None,
            vent=self._vent,
            transitions=tuple(self._transitions),
        )
        self._vent = False
        self._transitions = []
        return command

    # ----------------------------------------------------------------- safety

    def _check_safety(self) -> bool:
        """Fail the run on loss, fault, timeout or a stalled camera; True if it ended."""
        if not self.running:
            return False
        for name in self.needed_objects():
            health = self._statuses.get(name)
            if health is not None and health.level == ERROR:
                detail = f': {health.message}' if health.message else ''
                self.end(Phase.FAILED, f'{self.phase.value}: snake {name!r} lost{detail}')
                return True
        if self._driver_fault:
            self.end(Phase.FAILED, f'{self.phase.value}: driver fault: {self._driver_fault}')
            return True
        timeout = self.current.timeout_s()
        if self._now - self._phase_started > timeout:
            self.end(Phase.FAILED, f'{self.phase.value} timed out after {timeout:.1f} s '
                                   f'(stage {self.stage or "-"}; {self._situation()})')
            return True
        if (self._last_frame_now is not None
                and self._now - self._last_frame_now > self.config.vision_timeout_s):
            stall = self._vision_stall(self._last_frame_now)
            self.end(Phase.FAILED, f'{self.phase.value}: {stall}')
            return True
        return False

    def _vision_stall(self, last_frame_now: float) -> str:
        """Why no frame completed since ``last_frame_now``: the inputs that went quiet."""
        ago = self._now - last_frame_now
        if self._last_frame_stamp_ns is None:
            last = f'no frame complete since the start {ago:.2f} s ago'
        else:
            sec, nanosec = ns_to_sec_nanosec(self._last_frame_stamp_ns)
            last = f'last frame complete at stamp {sec}.{nanosec:09d}, {ago:.2f} s ago'
        detail = f'{last}; vision_timeout_s {self.config.vision_timeout_s}'
        quiet = self.inputs.quiet(last_frame_now, self._now)
        if quiet:
            return f'{", ".join(quiet)} ({detail})'
        if self.inputs.expected:
            return (f'no complete frame for {ago:.2f} s although {", ".join(self.inputs.expected)} '
                    f'arrive: their stamps do not match ({detail})')
        return f'no complete frame for {ago:.2f} s ({detail})'

    def _situation(self) -> str:
        distances = ', '.join(f'{k} {v:.1f} px' for k, v in self._last_distances.items())
        top = float(self.setpoints.max()) if self.setpoints.size else 0.0
        return f'distances: {distances or "none seen"}; highest set-point {top:.0f} Pa'

    def _usable(self, obs: Observation) -> bool:
        """Every needed snake is in the frame and tracked (degraded too, if so configured)."""
        accepted = (OK, WARN) if self.config.use_degraded_frames else (OK,)
        for name in self.needed_objects():
            if name not in obs.snakes:
                return False
            if self._statuses.get(name, Health(OK)).level not in accepted:
                return False
        return True
