"""The phase logic: calibrate, touch, grasp, extract, driven by what the camera sees.

A plain state machine (no rclpy): :meth:`Supervisor.step` takes one frame's
:class:`Observation` and returns the :class:`Command` it causes; :meth:`Supervisor.tick`
checks timeouts and health between frames; :meth:`start` and :meth:`abort` are the user's.
Time is always an input (``Observation.now`` or an explicit ``now``), so every transition is
reproducible from a scripted table of observations.

Safety first: a timeout, a lost snake (tracker status ERROR), a driver fault, a stalled
camera or an abort all end the run with zero set-points and a vent request.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from grasp_common.collision import outline_distance as polygon_distance
from grasp_common.polygons import centroid
from grasp_supervisor.calibration import ChamberChoice, chamber_gain, choose_chambers
from grasp_supervisor.chambers import CHAMBER_INDEX, CHAMBER_SUFFIXES, CHAMBERS, finger_of
from grasp_supervisor.config import RampConfig, SupervisorConfig
from grasp_supervisor.geometry import direction_towards
from grasp_supervisor.observation import ERROR, OK, WARN, Health, Observation, pair_key
from grasp_supervisor.phases import (
    ACTIVE_PHASES,
    PHASE_OF_TASK,
    Command,
    Phase,
    Transition,
)

# A pulse counts as measured through the pressure gauge only when the gauge shows at least
# this fraction of the commanded pulse; otherwise the set-point is the best estimate.
_MIN_GAUGE_FRACTION = 0.2


class _Frame:
    """One observation's geometry, with distances from ``/contacts`` or, if absent, computed."""

    def __init__(self, obs: Observation) -> None:
        self.obs = obs
        self._centroids: dict[str, np.ndarray] = {}

    def polygon(self, name: str) -> np.ndarray:
        return self.obs.snakes[name]

    def centroid(self, name: str) -> np.ndarray:
        if name not in self._centroids:
            self._centroids[name] = centroid(self.obs.snakes[name])
        return self._centroids[name]

    def distance(self, a: str, b: str) -> float:
        contact = self.obs.contacts.get(pair_key(a, b))
        if contact is not None and np.isfinite(contact.distance_px):
            return max(0.0, float(contact.distance_px))
        return polygon_distance(self.obs.snakes[a], self.obs.snakes[b])


@dataclass
class _Calibration:
    pairs: list[tuple[str, str, str]]  # (task, finger, target)
    fingers: list[str]
    index: int = 0  # which chamber suffix is being pulsed
    initial: dict[str, np.ndarray] = field(default_factory=dict)
    baseline: dict[str, np.ndarray] = field(default_factory=dict)
    gains: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class _Grasp:
    pressure: dict[str, float]
    start_distance: dict[str, float | None]
    contact_pressure: dict[str, float] = field(default_factory=dict)
    held_pressure: dict[str, float] = field(default_factory=dict)
    baseline: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class _Extract:
    fingers_start: np.ndarray | None = None
    target_start: np.ndarray | None = None


class Supervisor:
    """The state machine. Not thread-safe: the node calls it from one executor thread."""

    def __init__(self, config: SupervisorConfig) -> None:
        self.config = config
        self.phase = Phase.IDLE
        self.stage = ''
        self.attempt = 0
        self.progress = 0.0
        self.reason = 'waiting for start'
        self.degraded_frames = 0
        self.choices: dict[tuple[str, str], ChamberChoice] = {}
        self.setpoints = np.zeros(len(CHAMBERS))
        self.z_m = 0.0
        self._z_active = False
        self._tasks: tuple[str, ...] = ()
        self._task_index = -1
        self._now = 0.0
        self._stamp_ns = 0
        self._phase_started = 0.0
        self._stage_started = 0.0
        self._last_frame_now: float | None = None
        self._last_step_now: float | None = None
        self._statuses: dict[str, Health] = {}
        self._driver_fault: str | None = None
        self._pressures: Mapping[str, float] | None = None
        self._transitions: list[Transition] = []
        self._vent = False
        self._touch_pressure = 0.0
        self._touch_start_distance: float | None = None
        self._calibration: _Calibration | None = None
        self._grasp: _Grasp | None = None
        self._extract = _Extract()
        self._last_distances: dict[str, float] = {}

    # ----------------------------------------------------------------- the public interface

    @property
    def running(self) -> bool:
        return self.phase in ACTIVE_PHASES

    @property
    def commanding(self) -> bool:
        """Whether set-points are being held (an active phase, or done and holding)."""
        return self.running or self.phase is Phase.DONE

    @property
    def task(self) -> str:
        return self._tasks[self._task_index] if 0 <= self._task_index < len(self._tasks) else ''

    def needed_objects(self) -> tuple[str, ...]:
        """Snakes the current phase cannot do without."""
        cfg = self.config
        if self.phase is Phase.TOUCH:
            return (cfg.touch.finger, cfg.touch.target)
        if self.phase in (Phase.GRASP, Phase.EXTRACT):
            return (*cfg.grasp.fingers, cfg.grasp.target)
        if self.phase is Phase.CALIBRATE:
            return cfg.objects()
        return ()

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
        self._advance(f'started: {" → ".join(self._tasks)}')
        return True, self.reason, self._emit()

    def abort(self, now: float, stamp_ns: int | None = None,
              reason: str = 'abort requested') -> Command:
        """Vent and stop, whatever the phase."""
        self._begin_step(now, stamp_ns)
        self._end(Phase.ABORTED, reason)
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
            if not self._check_safety():
                if self._usable(obs):
                    self._dispatch(_Frame(obs), dt)
                else:
                    self.degraded_frames += 1
        return self._emit()

    def snapshot(self) -> dict[str, str]:
        """Everything worth showing on ``/supervisor/status``, as strings."""
        return {
            'phase': self.phase.value,
            'stage': self.stage,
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
        self.setpoints = np.zeros(len(CHAMBERS))
        self.z_m = 0.0
        self._z_active = False
        self._last_frame_now = self._now
        self._last_distances = {}
        self.choices = {}
        for task, finger, target in self._finger_targets():
            chambers = cfg.touch.chambers if task == 'touch' else cfg.grasp.chambers
            own = tuple(c for c in chambers if finger_of(c) == finger)
            self.choices[(task, finger)] = ChamberChoice(finger, target, own, 'configured')

    def _finger_targets(self) -> list[tuple[str, str, str]]:
        cfg = self.config
        pairs = []
        if 'touch' in self._tasks:
            pairs.append(('touch', cfg.touch.finger, cfg.touch.target))
        if 'grasp' in self._tasks:
            pairs += [('grasp', f, cfg.grasp.target) for f in cfg.grasp.fingers]
        return pairs

    def _transition(self, phase: Phase, reason: str) -> None:
        self.phase = phase
        self.reason = reason
        self._phase_started = self._now
        self._set_stage('')
        self._transitions.append(Transition(phase, reason))

    def _set_stage(self, stage: str) -> None:
        self.stage = stage
        self._stage_started = self._now

    def _elapsed_in_stage(self) -> float:
        return self._now - self._stage_started

    def _advance(self, reason: str) -> None:
        """The current task is done: enter the next one, or ``done``."""
        self._task_index += 1
        if self._task_index >= len(self._tasks):
            self.progress = 1.0
            self._transition(Phase.DONE, reason)
            return
        phase = PHASE_OF_TASK[self._tasks[self._task_index]]
        self.progress = 0.0
        self._transition(phase, reason)
        self._enter(phase)

    def _end(self, phase: Phase, reason: str) -> None:
        """Failed or aborted: zero every set-point, ask for a vent, stop commanding z."""
        self.setpoints = np.zeros(len(CHAMBERS))
        self._vent = True
        self._z_active = False
        self._transition(phase, reason)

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
            z_m=self.z_m if self._z_active and self.commanding else None,
            vent=self._vent,
            transitions=tuple(self._transitions),
        )
        self._vent = False
        self._transitions = []
        return command

    # ----------------------------------------------------------------- safety

    def _timeout_s(self) -> float:
        cfg = self.config
        return {
            Phase.CALIBRATE: cfg.calibration.timeout_s,
            Phase.TOUCH: cfg.touch.timeout_s,
            Phase.GRASP: cfg.grasp.timeout_s,
            Phase.EXTRACT: cfg.extract.timeout_s,
        }[self.phase]

    def _check_safety(self) -> bool:
        """Fail the run on loss, fault, timeout or a stalled camera; True if it ended."""
        if not self.running:
            return False
        for name in self.needed_objects():
            health = self._statuses.get(name)
            if health is not None and health.level == ERROR:
                detail = f': {health.message}' if health.message else ''
                self._end(Phase.FAILED, f'{self.phase.value}: snake {name!r} lost{detail}')
                return True
        if self._driver_fault:
            self._end(Phase.FAILED, f'{self.phase.value}: driver fault: {self._driver_fault}')
            return True
        timeout = self._timeout_s()
        if self._now - self._phase_started > timeout:
            self._end(Phase.FAILED, f'{self.phase.value} timed out after {timeout:.1f} s '
                                    f'(stage {self.stage or "-"}; {self._situation()})')
            return True
        if (self._last_frame_now is not None
                and self._now - self._last_frame_now > self.config.vision_timeout_s):
            self._end(Phase.FAILED, f'{self.phase.value}: no camera frame for '
                                    f'{self._now - self._last_frame_now:.2f} s '
                                    f'(vision_timeout_s {self.config.vision_timeout_s})')
            return True
        return False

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

    # ----------------------------------------------------------------- phases

    def _enter(self, phase: Phase) -> None:
        if phase is Phase.CALIBRATE:
            pairs = self._finger_targets()
            fingers = list(dict.fromkeys(f for _, f, _ in pairs))
            self._calibration = _Calibration(pairs=pairs, fingers=fingers)
            self._set_stage('baseline')
        elif phase is Phase.TOUCH:
            self._touch_pressure = 0.0
            self._touch_start_distance = None
            self._set_stage('approach')
        elif phase is Phase.GRASP:
            self._enter_grasp(release=False)
        elif phase is Phase.EXTRACT:
            self._extract = _Extract()
            self._z_active = True
            self._set_stage('lift')

    def _dispatch(self, frame: _Frame, dt: float) -> None:
        if self.phase is Phase.CALIBRATE:
            self._step_calibrate(frame)
        elif self.phase is Phase.TOUCH:
            self._step_touch(frame)
        elif self.phase is Phase.GRASP:
            self._step_grasp(frame, dt)
        elif self.phase is Phase.EXTRACT:
            self._step_extract(frame, dt)

    def _ramp(self, pressure: float, distance: float, ramp: RampConfig,
              chambers: tuple[str, ...]) -> float:
        """One frame's increase: slower near contact, capped, never far ahead of the gauge."""
        factor = 1.0
        if ramp.slow_zone_px > 0 and distance < ramp.slow_zone_px:
            factor = ramp.slow_fraction + (1.0 - ramp.slow_fraction) * distance / ramp.slow_zone_px
        target = min(self.config.max_pressure_pa, pressure + ramp.ramp_pa_per_frame * factor)
        if self.config.max_lead_pa > 0 and self._pressures:
            measured = [self._pressures[c] for c in chambers if c in self._pressures]
            if measured:
                target = min(target, min(measured) + self.config.max_lead_pa)
        return max(pressure, target)

    def _set(self, chambers: tuple[str, ...], pressure: float) -> None:
        pressure = float(np.clip(pressure, 0.0, self.config.max_pressure_pa))
        for chamber in chambers:
            self.setpoints[CHAMBER_INDEX[chamber]] = pressure

    def _note_distance(self, a: str, b: str, distance: float) -> None:
        self._last_distances[f'{a}|{b}'] = distance

    # calibrate ---------------------------------------------------------------

    def _step_calibrate(self, frame: _Frame) -> None:
        cal = self._calibration
        cfg = self.config.calibration
        assert cal is not None
        if not cal.initial:
            cal.initial = {name: frame.polygon(name) for name in self.config.objects()}
        for _, finger, target in cal.pairs:
            self._note_distance(finger, target, frame.distance(finger, target))
        if self.stage == 'baseline':
            self._start_pulse(frame)
        elif self.stage == 'pulse':
            touching = any(frame.distance(f, t) < self.config.contact_threshold_px
                           for _, f, t in cal.pairs)
            if self._elapsed_in_stage() >= cfg.pulse_s or touching:
                self._measure_pulse(frame)
                self._set_stage('settle')
        elif self.stage == 'settle' and self._elapsed_in_stage() >= cfg.settle_s:
            cal.index += 1
            if cal.index < len(CHAMBER_SUFFIXES):
                self._start_pulse(frame)
            else:
                self._finish_calibration()
                return
        elapsed = self._elapsed_in_stage()
        within = {'baseline': 0.0, 'pulse': 0.5 * min(1.0, elapsed / cfg.pulse_s),
                  'settle': 0.5 + 0.5 * min(1.0, elapsed / max(cfg.settle_s, 1e-9))}
        self.progress = (cal.index + within.get(self.stage, 0.0)) / len(CHAMBER_SUFFIXES)

    def _pulsed(self) -> tuple[str, ...]:
        cal = self._calibration
        assert cal is not None
        suffix = CHAMBER_SUFFIXES[cal.index]
        return tuple(f'{finger}_{suffix}' for finger in cal.fingers)

    def _start_pulse(self, frame: _Frame) -> None:
        """Remember where the fingers are, then inflate chamber ``index`` of each finger."""
        cal = self._calibration
        assert cal is not None
        cal.baseline = {f: frame.centroid(f).copy() for f in cal.fingers}
        self.setpoints = np.zeros(len(CHAMBERS))
        self._set(self._pulsed(), self.config.calibration.pulse_pa)
        self._set_stage('pulse')

    def _measure_pulse(self, frame: _Frame) -> None:
        """Gain of each pulsed chamber: finger motion over the pressure that caused it."""
        cal = self._calibration
        assert cal is not None
        pulse_pa = self.config.calibration.pulse_pa
        for chamber in self._pulsed():
            finger = finger_of(chamber)
            displacement = frame.centroid(finger) - cal.baseline[finger]
            pressure = pulse_pa
            measured = (self._pressures or {}).get(chamber)
            if measured is not None and measured >= _MIN_GAUGE_FRACTION * pulse_pa:
                pressure = float(measured)
            cal.gains[chamber] = chamber_gain(displacement, pressure)
        self.setpoints = np.zeros(len(CHAMBERS))

    def _finish_calibration(self) -> None:
        cal = self._calibration
        cfg = self.config
        assert cal is not None
        for task, finger, target in cal.pairs:
            direction = direction_towards(cal.initial[finger], cal.initial[target])
            gains = {c: g for c, g in cal.gains.items() if finger_of(c) == finger}
            fallback = self.choices[(task, finger)].chambers
            self.choices[(task, finger)] = choose_chambers(
                finger, target, gains, direction, cfg.calibration.pulse_pa,
                cfg.calibration.min_motion_px, cfg.calibration.min_alignment, fallback)
        self.setpoints = np.zeros(len(CHAMBERS))
        summary = '; '.join(c.describe() for c in self.choices.values())
        self._advance(f'calibrated: {summary}')

    # touch -------------------------------------------------------------------

    def _step_touch(self, frame: _Frame) -> None:
        cfg = self.config
        finger, target = cfg.touch.finger, cfg.touch.target
        chambers = self.choices[('touch', finger)].chambers
        distance = frame.distance(finger, target)
        self._note_distance(finger, target, distance)
        if self._touch_start_distance is None:
            self._touch_start_distance = max(distance, cfg.contact_threshold_px)
        self.progress = 1.0 - distance / self._touch_start_distance
        if distance < cfg.contact_threshold_px:
            self.progress = 1.0
            self._set_stage('hold')
            self._advance(f'touch: {finger} touches {target} ({distance:.2f} px < '
                          f'{cfg.contact_threshold_px} px) at {self._touch_pressure:.0f} Pa '
                          f'on {", ".join(chambers)}; holding')
            return
        self._touch_pressure = self._ramp(self._touch_pressure, distance, cfg.touch.ramp,
                                          chambers)
        self._set(chambers, self._touch_pressure)

    # grasp -------------------------------------------------------------------

    def _grasp_chambers(self, finger: str) -> tuple[str, ...]:
        return self.choices[('grasp', finger)].chambers

    def _enter_grasp(self, release: bool) -> None:
        fingers = self.config.grasp.fingers
        self._grasp = _Grasp(pressure={f: 0.0 for f in fingers},
                             start_distance={f: None for f in fingers})
        self._set_stage('release' if release else 'close')

    def _step_grasp(self, frame: _Frame, dt: float) -> None:
        cfg = self.config
        grasp = self._grasp
        assert grasp is not None
        fingers, target = cfg.grasp.fingers, cfg.grasp.target
        distances = {f: frame.distance(f, target) for f in fingers}
        for f, d in distances.items():
            self._note_distance(f, target, d)
        if self.stage == 'release':
            self._step_release(dt)
        elif self.stage == 'close':
            self._step_close(frame, distances)
        elif self.stage == 'settle':
            self.progress = 0.8 + 0.1 * min(1.0, self._elapsed_in_stage()
                                            / max(cfg.grasp.settle_s, 1e-9))
            if self._elapsed_in_stage() < cfg.grasp.settle_s:
                return
            opened = {f: d for f, d in distances.items() if d > cfg.extract.contact_open_px}
            if opened:
                self.reason = (f'grasp: contact opened while squeezing ({_fmt(opened)}); '
                               'closing again')
                self._set_stage('close')
            elif cfg.grasp.stability_check:
                self._start_stability(frame)
            else:
                self._advance(f'grasped {target}: {_fmt(distances)}; set-points '
                              f'{_fmt(grasp.pressure, "Pa", 0)}')
        elif self.stage == 'stability':
            self.progress = 0.9 + 0.1 * min(1.0, self._elapsed_in_stage()
                                            / cfg.grasp.stability_s)
            if self._elapsed_in_stage() >= cfg.grasp.stability_s:
                self._finish_stability(frame, distances)

    def _step_release(self, dt: float) -> None:
        """Vented: lower the arm back to the start and let the fingers open."""
        cfg = self.config
        self.setpoints = np.zeros(len(CHAMBERS))
        if self._z_active:
            self.z_m = max(0.0, self.z_m - cfg.extract.lower_rate_m_s * dt)
        self.progress = 0.0
        lowered = not self._z_active or self.z_m <= 0.0
        if lowered and self._elapsed_in_stage() >= cfg.grasp.release_s:
            self._set_stage('close')

    def _step_close(self, frame: _Frame, distances: dict[str, float]) -> None:
        cfg = self.config
        grasp = self._grasp
        assert grasp is not None
        threshold = cfg.contact_threshold_px
        for f, d in distances.items():
            if grasp.start_distance[f] is None:
                grasp.start_distance[f] = max(d, threshold)
        remaining = max(d / grasp.start_distance[f] for f, d in distances.items())
        self.progress = 0.8 * (1.0 - min(1.0, remaining))
        if all(d < threshold for d in distances.values()):
            margin = cfg.grasp.margin_for(self.attempt)
            grasp.contact_pressure = dict(grasp.pressure)
            for f in distances:
                squeezed = grasp.pressure[f] * (1.0 + margin) + cfg.grasp.margin_pa
                grasp.pressure[f] = min(cfg.max_pressure_pa, squeezed)
                self._set(self._grasp_chambers(f), grasp.pressure[f])
            self.reason = (f'grasp: both fingers touch {cfg.grasp.target} ({_fmt(distances)}) '
                           f'at {_fmt(grasp.contact_pressure, "Pa", 0)}; squeezing '
                           f'+{margin:.0%} + {cfg.grasp.margin_pa:.0f} Pa')
            self._set_stage('settle')
            return
        for f, d in distances.items():
            if d >= threshold:
                chambers = self._grasp_chambers(f)
                grasp.pressure[f] = self._ramp(grasp.pressure[f], d, cfg.grasp.ramp, chambers)
                self._set(chambers, grasp.pressure[f])

    def _start_stability(self, frame: _Frame) -> None:
        """Section III: push with one finger, yield with the other; the target must follow."""
        cfg = self.config
        grasp = self._grasp
        assert grasp is not None
        first, second = cfg.grasp.fingers
        grasp.held_pressure = dict(grasp.pressure)
        grasp.baseline = {n: frame.centroid(n).copy() for n in (first, second, cfg.grasp.target)}
        delta = cfg.grasp.stability_delta_pa
        self._set(self._grasp_chambers(first), grasp.pressure[first] + delta)
        self._set(self._grasp_chambers(second), max(0.0, grasp.pressure[second] - delta))
        self._set_stage('stability')

    def _finish_stability(self, frame: _Frame, distances: dict[str, float]) -> None:
        cfg = self.config
        grasp = self._grasp
        assert grasp is not None
        target = cfg.grasp.target
        for f in cfg.grasp.fingers:
            self._set(self._grasp_chambers(f), grasp.held_pressure[f])
        fingers_moved = np.mean([frame.centroid(f) - grasp.baseline[f]
                                 for f in cfg.grasp.fingers], axis=0)
        target_moved = frame.centroid(target) - grasp.baseline[target]
        mismatch = float(np.linalg.norm(target_moved - fingers_moved))
        opened = {f: d for f, d in distances.items() if d > cfg.extract.contact_open_px}
        if opened:
            self._retry(f'unstable grasp: contact opened under perturbation ({_fmt(opened)})')
        elif mismatch > cfg.grasp.stability_tolerance_px:
            self._retry(f'unstable grasp: {target} moved {np.linalg.norm(target_moved):.1f} px, '
                        f'the fingers {np.linalg.norm(fingers_moved):.1f} px (mismatch '
                        f'{mismatch:.1f} px > {cfg.grasp.stability_tolerance_px} px)')
        else:
            self._advance(f'grasped {target}, stable under perturbation (mismatch '
                          f'{mismatch:.1f} px); set-points {_fmt(grasp.pressure, "Pa", 0)}')

    def _retry(self, reason: str) -> None:
        """The grasp did not hold: release and try again with a larger margin, or give up."""
        cfg = self.config.grasp
        if self.attempt >= cfg.max_attempts:
            self._end(Phase.FAILED, f'{reason}; giving up after {self.attempt} of '
                                    f'{cfg.max_attempts} attempts')
            return
        self.attempt += 1
        self._task_index = self._tasks.index('grasp')
        self.setpoints = np.zeros(len(CHAMBERS))
        self._vent = True
        self._transition(Phase.GRASP, f'{reason}; releasing for attempt {self.attempt} of '
                                      f'{cfg.max_attempts} with margin '
                                      f'{cfg.margin_for(self.attempt):.0%}')
        self._enter_grasp(release=True)

    # extract -----------------------------------------------------------------

    def _step_extract(self, frame: _Frame, dt: float) -> None:
        cfg = self.config
        ext = self._extract
        fingers, target = cfg.grasp.fingers, cfg.grasp.target
        fingers_now = np.mean([frame.centroid(f) for f in fingers], axis=0)
        target_now = frame.centroid(target)
        if ext.fingers_start is None:
            ext.fingers_start, ext.target_start = fingers_now, target_now
        fingers_moved = fingers_now - ext.fingers_start
        target_moved = target_now - ext.target_start
        lag = float(np.linalg.norm(fingers_moved - target_moved))
        distances = {f: frame.distance(f, target) for f in fingers}
        for f, d in distances.items():
            self._note_distance(f, target, d)
        opened = {f: d for f, d in distances.items() if d > cfg.extract.contact_open_px}
        if lag > cfg.extract.slip_tolerance_px:
            against = float(fingers_moved @ target_moved) < 0
            how = 'moved against' if against else 'lagged'
            self._retry(f'slip: {target} {how} the fingers by {lag:.1f} px '
                        f'(> {cfg.extract.slip_tolerance_px} px) at z = {self.z_m:.4f} m')
            return
        if opened:
            self._retry(f'slip: contact opened during extraction ({_fmt(opened)} > '
                        f'{cfg.extract.contact_open_px} px) at z = {self.z_m:.4f} m')
            return
        lift = cfg.extract.lift_height_m
        if self.stage == 'lift':
            self.z_m = min(lift, self.z_m + cfg.extract.lift_rate_m_s * dt)
            self.progress = 0.95 * self.z_m / lift
            if self.z_m >= lift:
                self._set_stage('hold')
            return
        held = self._elapsed_in_stage()
        self.progress = 0.95 + 0.05 * min(1.0, held / max(cfg.extract.hold_s, 1e-9))
        if held < cfg.extract.hold_s:
            return
        rise = float(np.linalg.norm(fingers_moved))
        if rise < cfg.extract.min_rise_px:
            self._end(Phase.FAILED, f'extract: the fingers moved only {rise:.1f} px in the '
                                    f'image (< {cfg.extract.min_rise_px} px) while z rose to '
                                    f'{self.z_m:.4f} m: is the arm moving?')
            return
        self._advance(f'extracted: {target} moved {np.linalg.norm(target_moved):.1f} px with '
                      f'the fingers ({rise:.1f} px), lag {lag:.1f} px, z = {self.z_m:.4f} m')


def _fmt(values: Mapping[str, float], unit: str = 'px', digits: int = 2) -> str:
    return ', '.join(f'{k} {v:.{digits}f} {unit}' for k, v in values.items())
