"""The node's parameters: one table of names, defaults, descriptions and ranges.

The node declares exactly these (with a ``ParameterDescriptor`` each) and turns their
values into a :class:`SupervisorConfig` with :func:`build_config`; ``config/supervisor.yaml``
repeats the defaults (a test checks that it does). Kept free of rclpy so the table is
testable without ROS.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from grasp_supervisor.config import (
    CalibrationConfig,
    ExtractConfig,
    GraspConfig,
    RampConfig,
    SupervisorConfig,
    TouchConfig,
)


@dataclass(frozen=True)
class ParameterSpec:
    name: str
    default: Any
    description: str
    low: float | None = None  # inclusive range, for numbers
    high: float | None = None
    structural: bool = False  # changes what the run does: refused while a run is active

    @property
    def kind(self) -> str:
        """bool, int, float, str or str_list."""
        if isinstance(self.default, bool):
            return 'bool'
        if isinstance(self.default, int):
            return 'int'
        if isinstance(self.default, float):
            return 'float'
        if isinstance(self.default, str):
            return 'str'
        return 'str_list'


_S = ParameterSpec
PARAMETERS: tuple[ParameterSpec, ...] = (
    _S('tasks', ['calibrate', 'touch'],
       'Phases to run in order: calibrate (optional, first), touch, grasp, extract (after grasp)',
       structural=True),
    _S('autostart', False, 'Start the tasks by themselves once every input is live'),
    _S('contact_threshold_px', 1.0,
       'A finger touches an object when their snakes are closer than this (px)', 0.01, 50.0),
    _S('max_pressure_pa', 150000.0, 'Highest set-point ever commanded (Pa, gauge)', 1.0, 1.0e6),
    _S('max_lead_pa', 20000.0,
       'A ramped set-point may lead the measured pressure by at most this (Pa); 0 disables',
       0.0, 1.0e6),
    _S('vision_timeout_s', 1.0,
       'An active phase fails when no complete frame arrived for this long (s)', 0.05, 60.0),
    _S('use_degraded_frames', False,
       'Act on frames in which a needed snake is WARN (degraded); by default they are skipped'),
    _S('keepalive_period_s', 0.2,
       'Re-send the last command when no frame caused a new one for this long (s), so the '
       "driver's command watchdog does not vent a held grasp", 0.01, 10.0),
    _S('tick_rate_hz', 20.0, 'Rate of the timeout and keep-alive checks (Hz)', 1.0, 1000.0),
    _S('status_rate_hz', 5.0, 'Rate of /supervisor/status between transitions (Hz)', 0.1, 100.0),
    _S('driver_status_prefixes', ['driver', 'fma_gripper_driver'],
       'A /diagnostics status whose name starts with one of these is the driver\'s'),
    _S('driver_hardware_ids', ['fma_valve_board'],
       'A /diagnostics status with one of these hardware_ids is the driver\'s'),
    # calibrate
    _S('calibration.pulse_pa', 30000.0, 'Pressure of each calibration pulse (Pa)', 1.0, 1.0e6),
    _S('calibration.pulse_s', 0.5, 'Duration of each calibration pulse (s)', 0.01, 60.0),
    _S('calibration.settle_s', 0.7, 'Vented time after each pulse, to return (s)', 0.0, 60.0),
    _S('calibration.min_motion_px', 1.0,
       'Chambers must move the finger at least this far towards the target in a pulse (px)',
       0.0, 1000.0),
    _S('calibration.min_alignment', 0.5,
       'Cosine between the chambers\' motion and the direction to the target needed to use them',
       -1.0, 1.0),
    _S('calibration.timeout_s', 20.0, 'Calibration gives up after this (s)', 0.1, 3600.0),
    # touch
    _S('touch.finger', 'finger1', 'Finger that touches (its snake and chambers share the name)',
       structural=True),
    _S('touch.target', 'block', 'Object the finger touches', structural=True),
    _S('touch.chambers', ['finger1_a'],
       'Chambers to inflate when calibration is skipped or inconclusive', structural=True),
    _S('touch.ramp_pa_per_frame', 500.0, 'Set-point increase per frame while approaching (Pa)',
       0.001, 1.0e5),
    _S('touch.slow_zone_px', 10.0,
       'Within this distance (px) the ramp slows down linearly; 0 disables', 0.0, 1000.0),
    _S('touch.slow_fraction', 0.25, 'Slowest ramp, as a fraction of the full ramp', 0.01, 1.0),
    _S('touch.timeout_s', 30.0, 'Touch gives up after this (s)', 0.1, 3600.0),
    # grasp
    _S('grasp.fingers', ['finger1', 'finger2'], 'The two fingers that close on the target',
       structural=True),
    _S('grasp.target', 'bolt', 'Object to grasp (and extract)', structural=True),
    _S('grasp.chambers', ['finger1_a', 'finger2_a'],
       'Chambers to inflate when calibration is skipped or inconclusive', structural=True),
    _S('grasp.ramp_pa_per_frame', 500.0, 'Set-point increase per frame while closing (Pa)',
       0.001, 1.0e5),
    _S('grasp.slow_zone_px', 10.0,
       'Within this distance (px) the ramp slows down linearly; 0 disables', 0.0, 1000.0),
    _S('grasp.slow_fraction', 0.25, 'Slowest ramp, as a fraction of the full ramp', 0.01, 1.0),
    _S('grasp.margin_fraction', 0.2,
       'Extra pressure after both contacts, as a fraction of the contact pressure', 0.0, 10.0),
    _S('grasp.margin_pa', 0.0, 'Extra pressure after both contacts, added (Pa)', 0.0, 1.0e6),
    _S('grasp.margin_increase_fraction', 0.25,
       'Added to margin_fraction on every regrasp after a slip', 0.0, 10.0),
    _S('grasp.settle_s', 0.5, 'Hold after squeezing before the grasp counts (s)', 0.0, 60.0),
    _S('grasp.stability_check', False,
       'Perturb the fingers after the grasp and check the target moves with them'),
    _S('grasp.stability_delta_pa', 3000.0,
       'Perturbation: one finger this much more, the other this much less (Pa)', 0.0, 1.0e6),
    _S('grasp.stability_s', 0.5, 'Duration of the perturbation (s)', 0.01, 60.0),
    _S('grasp.stability_tolerance_px', 2.0,
       'Largest difference between target and finger motion in the perturbation (px)',
       0.0, 1000.0),
    _S('grasp.release_s', 1.0, 'Vented time before a regrasp (s)', 0.0, 60.0),
    _S('grasp.max_attempts', 3, 'Grasp attempts before the task fails', 1, 100),
    _S('grasp.timeout_s', 30.0, 'Each grasp attempt gives up after this (s)', 0.1, 3600.0),
    # extract
    _S('extract.lift_height_m', 0.03, 'Lift the gripper this high (m)', 0.0001, 10.0),
    _S('extract.lift_rate_m_s', 0.01, 'Lift speed of /arm/z_command (m/s)', 0.0001, 10.0),
    _S('extract.lower_rate_m_s', 0.02, 'Lowering speed before a regrasp (m/s)', 0.0001, 10.0),
    _S('extract.slip_tolerance_px', 3.0,
       'The target slipped when its displacement differs from the fingers\' by more (px)',
       0.01, 1000.0),
    _S('extract.contact_open_px', 3.0,
       'A contact has opened when a finger–target distance exceeds this (px)', 0.01, 1000.0),
    _S('extract.min_rise_px', 3.0,
       'The fingers must have moved at least this far in the image by the end (px)',
       0.0, 10000.0),
    _S('extract.hold_s', 0.5, 'Hold at the top, still watching for slip, before done (s)',
       0.0, 60.0),
    _S('extract.timeout_s', 20.0, 'Extraction gives up after this (s)', 0.1, 3600.0),
)
SPECS: dict[str, ParameterSpec] = {spec.name: spec for spec in PARAMETERS}


def defaults() -> dict[str, Any]:
    """Every parameter's default, by name."""
    return {spec.name: spec.default for spec in PARAMETERS}


def range_errors(values: Mapping[str, Any]) -> list[str]:
    """Values outside their declared range or of the wrong kind."""
    errors = []
    for name, value in values.items():
        spec = SPECS.get(name)
        if spec is None:
            continue
        if spec.kind in ('int', 'float'):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                errors.append(f'{name} must be a number (got {value!r})')
                continue
            if value != value:  # NaN
                errors.append(f'{name} is NaN')
            elif spec.low is not None and not spec.low <= value <= spec.high:
                errors.append(f'{name} must be in [{spec.low}, {spec.high}] (got {value})')
    return errors


def build_config(values: Mapping[str, Any]) -> SupervisorConfig:
    """A :class:`SupervisorConfig` from flat parameter values (missing ones: defaults)."""
    v = {**defaults(), **values}

    def ramp(task: str) -> RampConfig:
        return RampConfig(
            ramp_pa_per_frame=float(v[f'{task}.ramp_pa_per_frame']),
            slow_zone_px=float(v[f'{task}.slow_zone_px']),
            slow_fraction=float(v[f'{task}.slow_fraction']),
        )

    return SupervisorConfig(
        tasks=tuple(v['tasks']),
        contact_threshold_px=float(v['contact_threshold_px']),
        max_pressure_pa=float(v['max_pressure_pa']),
        max_lead_pa=float(v['max_lead_pa']),
        vision_timeout_s=float(v['vision_timeout_s']),
        use_degraded_frames=bool(v['use_degraded_frames']),
        calibration=CalibrationConfig(
            pulse_pa=float(v['calibration.pulse_pa']),
            pulse_s=float(v['calibration.pulse_s']),
            settle_s=float(v['calibration.settle_s']),
            min_motion_px=float(v['calibration.min_motion_px']),
            min_alignment=float(v['calibration.min_alignment']),
            timeout_s=float(v['calibration.timeout_s']),
        ),
        touch=TouchConfig(
            finger=str(v['touch.finger']),
            target=str(v['touch.target']),
            chambers=tuple(v['touch.chambers']),
            ramp=ramp('touch'),
            timeout_s=float(v['touch.timeout_s']),
        ),
        grasp=GraspConfig(
            fingers=tuple(v['grasp.fingers']),
            target=str(v['grasp.target']),
            chambers=tuple(v['grasp.chambers']),
            ramp=ramp('grasp'),
            margin_fraction=float(v['grasp.margin_fraction']),
            margin_pa=float(v['grasp.margin_pa']),
            margin_increase_fraction=float(v['grasp.margin_increase_fraction']),
            settle_s=float(v['grasp.settle_s']),
            stability_check=bool(v['grasp.stability_check']),
            stability_delta_pa=float(v['grasp.stability_delta_pa']),
            stability_s=float(v['grasp.stability_s']),
            stability_tolerance_px=float(v['grasp.stability_tolerance_px']),
            release_s=float(v['grasp.release_s']),
            max_attempts=int(v['grasp.max_attempts']),
            timeout_s=float(v['grasp.timeout_s']),
        ),
        extract=ExtractConfig(
            lift_height_m=float(v['extract.lift_height_m']),
            lift_rate_m_s=float(v['extract.lift_rate_m_s']),
            lower_rate_m_s=float(v['extract.lower_rate_m_s']),
            slip_tolerance_px=float(v['extract.slip_tolerance_px']),
            contact_open_px=float(v['extract.contact_open_px']),
            min_rise_px=float(v['extract.min_rise_px']),
            hold_s=float(v['extract.hold_s']),
            timeout_s=float(v['extract.timeout_s']),
        ),
    )


def config_errors(values: Mapping[str, Any]) -> list[str]:
    """Range errors and consistency errors of a set of flat values, all at once."""
    errors = range_errors(values)
    try:
        config = build_config(values)
    except (TypeError, ValueError) as exc:
        return [*errors, f'bad parameter value: {exc}']
    return errors + config.errors()
