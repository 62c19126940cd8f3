"""The node's parameters: one table of names, descriptions and ranges.

Parameters that configure the phase logic set a field of :class:`SupervisorConfig` and take
their default from it; the others (autostart, rates, how to recognise the driver) are the
node's own. The node declares exactly these through :mod:`grasp_runtime.node_parameters`;
``config/supervisor.yaml`` repeats the defaults (a test checks that it does). Kept free of
rclpy so the table is testable without ROS.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from grasp_common.polygon_wire import DEFAULT_MAX_POLYGON_POINTS
from grasp_runtime.parameter_spec import ParameterSpec, check_values, field_parameter
from grasp_runtime.parameter_spec import build_config as build_from_values
from grasp_runtime.priority import priority_specs
from grasp_supervisor.config import SupervisorConfig

STRUCTURAL = frozenset({'structural'})  # changes what the run does: refused while it runs


def _field(path: str, description: str, low: float | None = None, high: float | None = None,
       **options: Any) -> ParameterSpec:
    """A parameter that sets a field of :class:`SupervisorConfig` (its default is the field's)."""
    return field_parameter(SupervisorConfig, path, description, low, high, **options)


def _ramp_fields(phase: str, moving: str) -> tuple[ParameterSpec, ...]:
    """The three parameters of a phase's pressure ramp (``<phase>.ramp_pa_per_frame``, ...)."""
    return (
        _field(f'{phase}.ramp.ramp_pa_per_frame',
               f'Set-point increase per frame while {moving} (Pa)',
               0.001, 1.0e5, name=f'{phase}.ramp_pa_per_frame'),
        _field(f'{phase}.ramp.slow_zone_px',
               'Within this distance (px) the ramp slows down linearly; 0 disables',
               0.0, 1000.0, name=f'{phase}.slow_zone_px'),
        _field(f'{phase}.ramp.slow_fraction',
               'Slowest ramp, as a fraction of the full ramp',
               0.01, 1.0, name=f'{phase}.slow_fraction'),
    )


PARAMETERS: tuple[ParameterSpec, ...] = (
    *priority_specs(-10),
    _field('tasks',
       'Phases to run in order: calibrate (optional, first), touch, grasp, extract (after grasp)',
       tags=STRUCTURAL),
    ParameterSpec('autostart', False, 'Start the tasks by themselves once every input is live'),
    _field('contact_threshold_px',
       'A finger touches an object when their snakes are closer than this (px)',
       0.01, 50.0),
    _field('max_pressure_pa', 'Highest set-point ever commanded (Pa, gauge)', 1.0, 1.0e6),
    _field('max_lead_pa',
       'A ramped set-point may lead the measured pressure by at most this (Pa); 0 disables',
       0.0, 1.0e6),
    _field('vision_timeout_s',
       'An active phase fails when no complete frame arrived for this long (s)',
       0.05, 60.0),
    _field('use_degraded_frames',
       'Act on frames in which a needed snake is WARN (degraded); by default they are skipped'),
    ParameterSpec('keepalive_period_s', 0.2,
                  'Re-send the last command when no frame caused a new one for this long (s), '
                  "so the driver's command watchdog does not vent a held grasp", 0.01, 10.0),
    ParameterSpec('tick_rate_hz',
                  20.0,
                  'Rate of the timeout and keep-alive checks (Hz)',
                  1.0, 1000.0),
    ParameterSpec('status_rate_hz',
                  5.0,
                  'Rate of /supervisor/status between transitions (Hz)',
                  0.1, 100.0),
    ParameterSpec('driver_status_prefixes',
                  ['driver', 'fma_gripper_driver'],
                  'A /diagnostics status whose name starts with one of these is the driver\'s'),
    ParameterSpec('driver_hardware_ids',
                  ['fma_valve_board'],
                  'A /diagnostics status with one of these hardware_ids is the driver\'s'),
    ParameterSpec('max_polygon_points', DEFAULT_MAX_POLYGON_POINTS,
                  'A /snakes/<object> polygon with more points is dropped unread (counted, '
                  'one warning per topic per 5 s)', 3, 1_000_000),
    # calibrate
    _field('calibration.pulse_pa', 'Pressure of each calibration pulse (Pa)', 1.0, 1.0e6),
    _field('calibration.pulse_s', 'Duration of each calibration pulse (s)', 0.01, 60.0),
    _field('calibration.settle_s', 'Vented time after each pulse, to return (s)', 0.0, 60.0),
    _field('calibration.min_motion_px',
       'Chambers must move the finger at least this far towards the target in a pulse (px)',
       0.0, 1000.0),
    _field('calibration.min_alignment',
       'Cosine between the chambers\' motion and the direction to the target needed to use them',
       -1.0, 1.0),
    _field('calibration.timeout_s', 'Calibration gives up after this (s)', 0.1, 3600.0),
    # touch
    _field('touch.finger',
       'Finger that touches (its snake and chambers share the name)',
       tags=STRUCTURAL),
    _field('touch.target', 'Object the finger touches', tags=STRUCTURAL),
    _field('touch.chambers',
       'Chambers to inflate when calibration is skipped or inconclusive',
       tags=STRUCTURAL),
    *_ramp_fields('touch', 'approaching'),
    _field('touch.timeout_s', 'Touch gives up after this (s)', 0.1, 3600.0),
    # grasp
    _field('grasp.fingers', 'The two fingers that close on the target', tags=STRUCTURAL),
    _field('grasp.target', 'Object to grasp (and extract)', tags=STRUCTURAL),
    _field('grasp.chambers',
       'Chambers to inflate when calibration is skipped or inconclusive',
       tags=STRUCTURAL),
    *_ramp_fields('grasp', 'closing'),
    _field('grasp.margin_fraction',
       'Extra pressure after both contacts, as a fraction of the contact pressure',
       0.0, 10.0),
    _field('grasp.margin_pa', 'Extra pressure after both contacts, added (Pa)', 0.0, 1.0e6),
    _field('grasp.margin_increase_fraction',
       'Added to margin_fraction on every regrasp after a slip',
       0.0, 10.0),
    _field('grasp.settle_s', 'Hold after squeezing before the grasp counts (s)', 0.0, 60.0),
    _field('grasp.stability_check',
       'Perturb the fingers after the grasp and check the target moves with them'),
    _field('grasp.stability_delta_pa',
       'Perturbation: one finger this much more, the other this much less (Pa)',
       0.0, 1.0e6),
    _field('grasp.stability_s', 'Duration of the perturbation (s)', 0.01, 60.0),
    _field('grasp.stability_tolerance_px',
       'Largest difference between target and finger motion in the perturbation (px)',
       0.0, 1000.0),
    _field('grasp.release_s', 'Vented time before a regrasp (s)', 0.0, 60.0),
    _field('grasp.max_attempts', 'Grasp attempts before the task fails', 1, 100),
    _field('grasp.timeout_s', 'Each grasp attempt gives up after this (s)', 0.1, 3600.0),
    # extract
    _field('extract.lift_height_m', 'Lift the gripper this high (m)', 0.0001, 10.0),
    _field('extract.lift_rate_m_s', 'Lift speed of /arm/z_command (m/s)', 0.0001, 10.0),
    _field('extract.lower_rate_m_s', 'Lowering speed before a regrasp (m/s)', 0.0001, 10.0),
    _field('extract.slip_tolerance_px',
       'The target slipped when its displacement differs from the fingers\' by more (px)',
       0.01, 1000.0),
    _field('extract.contact_open_px',
       'A contact has opened when a finger–target distance exceeds this (px)',
       0.01, 1000.0),
    _field('extract.min_rise_px',
       'The fingers must have moved at least this far in the image by the end (px)',
       0.0, 10000.0),
    _field('extract.hold_s', 'Hold at the top, still watching for slip, before done (s)',
           0.0, 60.0),
    _field('extract.timeout_s', 'Extraction gives up after this (s)', 0.1, 3600.0),
)
SPECS: dict[str, ParameterSpec] = {spec.name: spec for spec in PARAMETERS}


def defaults() -> dict[str, Any]:
    """Every parameter's default, by name."""
    return {spec.name: spec.default for spec in PARAMETERS}


def build_config(values: Mapping[str, Any]) -> SupervisorConfig:
    """A :class:`SupervisorConfig` from flat parameter values (missing ones: defaults)."""
    return build_from_values(SupervisorConfig, PARAMETERS, values)


def config_errors(values: Mapping[str, Any]) -> list[str]:
    """Type and range errors and consistency errors of a set of flat values, all at once."""
    errors = check_values(PARAMETERS, values)
    # the consistency of the rest, each bad value left at its default
    usable = {name: value for name, value in values.items()
              if name in SPECS and not check_values((SPECS[name],), {name: value})}
    return errors + build_config(usable).errors()
