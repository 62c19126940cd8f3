"""The supervisor's configuration as typed, validated data.

The defaults here are the parameters' defaults (:mod:`grasp_supervisor.parameters` declares
each field as a parameter and builds the configuration from the values);
:meth:`SupervisorConfig.errors` lists every inconsistency at once, so a user fixing a YAML
file sees all of them in one go.
"""

from __future__ import annotations

from dataclasses import dataclass

from grasp_common.chambers import CHAMBER_INDEX, FINGER_NAMES, finger_of

TASKS: tuple[str, ...] = ('calibrate', 'touch', 'grasp', 'extract')


@dataclass(frozen=True)
class CalibrationConfig:
    """Pulse each chamber, watch the finger snakes move, pick the chambers that help."""

    pulse_pa: float = 30000.0
    pulse_s: float = 0.5
    settle_s: float = 0.7
    min_motion_px: float = 1.0
    min_alignment: float = 0.5
    timeout_s: float = 20.0


@dataclass(frozen=True)
class RampConfig:
    """Raise pressure a little per frame, more gently inside ``slow_zone_px`` of contact."""

    ramp_pa_per_frame: float = 500.0
    slow_zone_px: float = 10.0
    slow_fraction: float = 0.25


@dataclass(frozen=True)
class TouchConfig:
    """Section V: one finger moves until its snake touches the target's."""

    finger: str = 'finger1'
    target: str = 'block'
    chambers: tuple[str, ...] = ('finger1_a',)
    ramp: RampConfig = RampConfig()
    timeout_s: float = 30.0


@dataclass(frozen=True)
class GraspConfig:
    """Section VI, first part: two fingers close on the target, then squeeze a margin more."""

    fingers: tuple[str, ...] = ('finger1', 'finger2')
    target: str = 'bolt'
    chambers: tuple[str, ...] = ('finger1_a', 'finger2_a')
    ramp: RampConfig = RampConfig()
    margin_fraction: float = 0.2
    margin_pa: float = 0.0
    margin_increase_fraction: float = 0.25
    settle_s: float = 0.5
    stability_check: bool = False
    stability_delta_pa: float = 3000.0
    stability_s: float = 0.5
    stability_tolerance_px: float = 2.0
    release_s: float = 1.0
    max_attempts: int = 3
    timeout_s: float = 30.0

    def margin_for(self, attempt: int) -> float:
        """Fractional margin of attempt 1, 2, …: every retry squeezes harder."""
        return self.margin_fraction + (attempt - 1) * self.margin_increase_fraction


@dataclass(frozen=True)
class ExtractConfig:
    """Section VI, second part: lift and check by vision that the target comes along."""

    lift_height_m: float = 0.03
    lift_rate_m_s: float = 0.01
    lower_rate_m_s: float = 0.02
    slip_tolerance_px: float = 3.0
    contact_open_px: float = 3.0
    min_rise_px: float = 3.0
    hold_s: float = 0.5
    timeout_s: float = 20.0


@dataclass(frozen=True)
class SupervisorConfig:
    tasks: tuple[str, ...] = ('calibrate', 'touch')
    contact_threshold_px: float = 1.0
    max_pressure_pa: float = 150000.0
    max_lead_pa: float = 20000.0
    vision_timeout_s: float = 1.0
    use_degraded_frames: bool = False
    calibration: CalibrationConfig = CalibrationConfig()
    touch: TouchConfig = TouchConfig()
    grasp: GraspConfig = GraspConfig()
    extract: ExtractConfig = ExtractConfig()

    def objects(self) -> tuple[str, ...]:
        """Every snake the configured tasks need, in a stable order."""
        names: list[str] = []
        if 'touch' in self.tasks:
            names += [self.touch.finger, self.touch.target]
        if 'grasp' in self.tasks or 'extract' in self.tasks:
            names += [*self.grasp.fingers, self.grasp.target]
        return tuple(dict.fromkeys(names))

    def pairs(self) -> tuple[tuple[str, str], ...]:
        """Every finger–target pair whose distance the tasks need."""
        pairs: list[tuple[str, str]] = []
        if 'touch' in self.tasks:
            pairs.append((self.touch.finger, self.touch.target))
        if 'grasp' in self.tasks or 'extract' in self.tasks:
            pairs += [(f, self.grasp.target) for f in self.grasp.fingers]
        return tuple(dict.fromkeys(pairs))

    def errors(self) -> list[str]:
        """Every problem of this configuration, as sentences; empty when it is usable."""
        errors: list[str] = []
        errors += _task_errors(self.tasks)
        positive = {
            'contact_threshold_px': self.contact_threshold_px,
            'max_pressure_pa': self.max_pressure_pa,
            'vision_timeout_s': self.vision_timeout_s,
            'calibration.pulse_pa': self.calibration.pulse_pa,
            'calibration.pulse_s': self.calibration.pulse_s,
            'calibration.timeout_s': self.calibration.timeout_s,
            'touch.ramp_pa_per_frame': self.touch.ramp.ramp_pa_per_frame,
            'touch.slow_fraction': self.touch.ramp.slow_fraction,
            'touch.timeout_s': self.touch.timeout_s,
            'grasp.ramp_pa_per_frame': self.grasp.ramp.ramp_pa_per_frame,
            'grasp.slow_fraction': self.grasp.ramp.slow_fraction,
            'grasp.stability_s': self.grasp.stability_s,
            'grasp.timeout_s': self.grasp.timeout_s,
            'extract.lift_height_m': self.extract.lift_height_m,
            'extract.lift_rate_m_s': self.extract.lift_rate_m_s,
            'extract.lower_rate_m_s': self.extract.lower_rate_m_s,
            'extract.slip_tolerance_px': self.extract.slip_tolerance_px,
            'extract.timeout_s': self.extract.timeout_s,
        }
        errors += [f'{name} must be > 0 (got {value})' for name, value in positive.items()
                   if not value > 0]
        non_negative = {
            'max_lead_pa': self.max_lead_pa,
            'calibration.settle_s': self.calibration.settle_s,
            'calibration.min_motion_px': self.calibration.min_motion_px,
            'touch.slow_zone_px': self.touch.ramp.slow_zone_px,
            'grasp.slow_zone_px': self.grasp.ramp.slow_zone_px,
            'grasp.margin_fraction': self.grasp.margin_fraction,
            'grasp.margin_pa': self.grasp.margin_pa,
            'grasp.margin_increase_fraction': self.grasp.margin_increase_fraction,
            'grasp.settle_s': self.grasp.settle_s,
            'grasp.stability_delta_pa': self.grasp.stability_delta_pa,
            'grasp.stability_tolerance_px': self.grasp.stability_tolerance_px,
            'grasp.release_s': self.grasp.release_s,
            'extract.min_rise_px': self.extract.min_rise_px,
            'extract.hold_s': self.extract.hold_s,
        }
        errors += [f'{name} must be >= 0 (got {value})' for name, value in non_negative.items()
                   if not value >= 0]
        for name, fraction in (('touch.slow_fraction', self.touch.ramp.slow_fraction),
                               ('grasp.slow_fraction', self.grasp.ramp.slow_fraction)):
            if fraction > 1:
                errors.append(f'{name} must be <= 1 (got {fraction})')
        if not -1 <= self.calibration.min_alignment <= 1:
            errors.append(
                f'calibration.min_alignment is a cosine, in [-1, 1] '
                f'(got {self.calibration.min_alignment})'
            )
        if self.calibration.pulse_pa > self.max_pressure_pa:
            errors.append(
                f'calibration.pulse_pa ({self.calibration.pulse_pa}) exceeds max_pressure_pa '
                f'({self.max_pressure_pa})'
            )
        if self.grasp.max_attempts < 1:
            errors.append(f'grasp.max_attempts must be >= 1 (got {self.grasp.max_attempts})')
        if self.extract.contact_open_px < self.contact_threshold_px:
            errors.append(
                f'extract.contact_open_px ({self.extract.contact_open_px}) must be >= '
                f'contact_threshold_px ({self.contact_threshold_px})'
            )
        if 'touch' in self.tasks:
            errors += _finger_errors('touch', (self.touch.finger,), self.touch.target,
                                     self.touch.chambers)
        if 'grasp' in self.tasks:
            if len(self.grasp.fingers) != 2 or len(set(self.grasp.fingers)) != 2:
                fingers = list(self.grasp.fingers)
                errors.append(f'grasp.fingers must name two different fingers (got {fingers})')
            errors += _finger_errors('grasp', self.grasp.fingers, self.grasp.target,
                                     self.grasp.chambers)
        return errors


def _task_errors(tasks: tuple[str, ...]) -> list[str]:
    if not tasks:
        return [f'tasks is empty; give a sequence of {", ".join(TASKS)}']
    errors = [f'unknown task {t!r} in tasks (known: {", ".join(TASKS)})'
              for t in tasks if t not in TASKS]
    if len(set(tasks)) != len(tasks):
        errors.append(f'tasks repeats a task: {list(tasks)}')
    if 'calibrate' in tasks and tasks[0] != 'calibrate':
        errors.append('calibrate must be the first task (it chooses the chambers for the rest)')
    if tasks == ('calibrate',):
        errors.append('calibrate alone has nothing to calibrate for: add touch or grasp')
    for i, task in enumerate(tasks):
        if task == 'extract' and (i == 0 or tasks[i - 1] != 'grasp'):
            errors.append('extract must come right after grasp (it lifts what was grasped)')
    return errors


def _finger_errors(task: str, fingers: tuple[str, ...], target: str,
                   chambers: tuple[str, ...]) -> list[str]:
    errors = [f'{task}: unknown finger {f!r} (fingers are {", ".join(FINGER_NAMES)})'
              for f in fingers if f not in FINGER_NAMES]
    if not target or target in fingers:
        errors.append(f'{task}.target must name an object other than the fingers (got {target!r})')
    unknown = [c for c in chambers if c not in CHAMBER_INDEX]
    errors += [f'{task}.chambers: unknown chamber {c!r}' for c in unknown]
    known = [c for c in chambers if c in CHAMBER_INDEX]
    foreign = [c for c in known if finger_of(c) not in fingers]
    if foreign:
        errors.append(f'{task}.chambers {foreign} belong to no finger of {task} {list(fingers)}')
    for finger in fingers:
        if finger in FINGER_NAMES and not any(finger_of(c) == finger for c in known):
            errors.append(
                f'{task}.chambers has no chamber of {finger}: the fallback chamber map needs one'
            )
    return errors
