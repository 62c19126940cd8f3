"""The ``driver`` node: a thin ROS shell around :class:`~fma_gripper_driver.driver_core.DriverCore`.

Topics: ``fma/command`` (in), ``fma/state`` and ``/diagnostics`` (out); services ``fma/vent``
and ``fma/enable``. Every callback is guarded: an exception vents the board and is logged,
it never reaches the executor. Destroying the node (also after SIGINT/SIGTERM, which
``grasp_runtime.run_node`` turns into the end of the spin, the context still valid) vents and
waits for the board's confirmation before the process exits.

Time: the control loop, ``fma/state`` and ``/diagnostics`` run on a steady-clock timer and
the core's ``now`` is ``time.monotonic()``, because they serve the physical board (its
heartbeat, the link time-out) and a paused ``/clock`` must not stop them. The command
time-out runs on the node's ROS clock, which follows ``use_sim_time``: a bag replayed on its
own clock, slower or paused, holds its commands as long as they are fresh in ROS time.
A command's header stamp is compared with the ROS clock (the clock the camera stamps its
frames on: system time, or ``/clock`` with ``use_sim_time``): one older than
``command_timeout`` is ignored (see :mod:`fma_gripper_driver.driver_core`, "Stale commands").
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import functools
import math
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.logging import get_logger
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from fma_gripper_driver.backends import BACKEND_KINDS, BackendSettings, create_backend
from fma_gripper_driver.driver_core import (
    DriverConfig,
    DriverCore,
    DriverDiagnostics,
    LinkState,
)
from fma_gripper_driver.emulator.board_model import BoardConfig
from fma_gripper_driver.protocol.flags import describe_flags
from grasp_common.chambers import CHAMBER_NAMES
from grasp_common.stamps import stamp_to_ns
from grasp_runtime import run_node
from grasp_runtime.node_parameters import NodeParameters, ParameterError
from grasp_runtime.parameter_spec import ParameterSpec, build_config, field_parameter
from grasp_runtime.priority import priority_specs

NODE_NAME = 'driver'


class ConfigurationError(Exception):
    """A parameter the node cannot start with; the message names it and says why."""


def _backend(path: str, description: str, low: float | None = None,
             high: float | None = None, **options: Any) -> ParameterSpec:
    return field_parameter(BackendSettings, path, description, low, high, **options)


def _driver(path: str, description: str, low: float | None = None,
            high: float | None = None, **options: Any) -> ParameterSpec:
    return field_parameter(DriverConfig, path, description, low, high, **options)


_SIM_BOARD = 'sim_board.pneumatics.'
PARAMETERS: tuple[ParameterSpec, ...] = (
    # Above the vision's: a command time-out's vent never waits behind a frame.
    *priority_specs(-15),
    _backend('kind', 'valve board backend: sim, serial or can', name='backend',
             choices=BACKEND_KINDS, read_only=True),
    _backend('port', 'serial port as a pyserial URL: /dev/ttyUSB0, a pty path, '
             'socket://host:port, loop://', read_only=True),
    _backend('baudrate', 'serial baud rate (8N1)', 1200, 4_000_000, read_only=True),
    _backend('can_interface', 'python-can interface (socketcan, virtual, ...)', read_only=True),
    _backend('can_channel', 'python-can channel (can0, vcan0, a virtual bus name)',
             read_only=True),
    _backend('can_bitrate', 'CAN bit rate (ignored by virtual buses)', 10_000, 1_000_000,
             read_only=True),
    _driver('max_pressure_pa', 'set-points are clamped to [0, this] gauge Pa (and to the board '
            'limit)', 1.0, 1_000_000.0),
    _driver('command_timeout_s', 'vent when no command has arrived for this many seconds',
            0.05, 3600.0, name='command_timeout'),
    ParameterSpec('state_rate', 50.0, 'rate of fma/state, Hz', 1.0, 1000.0, read_only=True),
    ParameterSpec('loop_rate', 50.0, 'rate of the control loop that sends set-points, Hz',
                  1.0, 1000.0, read_only=True),
    ParameterSpec('diagnostics_rate', 2.0, 'rate of /diagnostics, Hz', 0.1, 100.0,
                  read_only=True),
    _driver('max_rate_pa_per_s', 'largest change of a set-point per second (venting is not '
            'limited)', 1.0, 100_000_000.0),
    _backend(_SIM_BOARD + 'time_constant_s', 'sim backend: first-order time constant of a '
             'chamber, s', 0.001, 60.0, name='time_constant'),
    _backend(_SIM_BOARD + 'supply_pressure_pa', 'sim backend: supply pressure, the most a '
             'chamber can reach, Pa', 1.0, 10_000_000.0, name='supply_pressure_pa'),
    _backend(_SIM_BOARD + 'vent_rate_pa_per_s', 'sim backend: pressure drop of a vented '
             'chamber, Pa/s', 1.0, 1_000_000_000.0, name='vent_rate_pa_per_s'),
    _backend('sim_board.max_setpoint_pa', 'sim backend: the simulated board refuses '
             'set-points above this, Pa', 1, 10_000_000, name='board_max_pa', read_only=True),
    _backend('heartbeat_period', 'serial/can: send a heartbeat when nothing else was sent for '
             'this long, s (the board vents after 0.5 s without one)', 0.01, 0.4,
             read_only=True),
    _backend('ack_timeout', 'serial: wait this long for an ACK before resending, s',
             0.005, 2.0, read_only=True),
    _backend('max_retries', 'serial: resends before the link counts as lost', 0, 20,
             read_only=True),
    _driver('link_timeout_s', 'the link counts as lost when the board has sent no state for '
            'this long, s', 0.05, 10.0, name='link_timeout'),
    _driver('reconnect_min_s', 'first delay between reconnection attempts, s (doubles up to '
            'the maximum)', 0.01, 60.0, name='reconnect_backoff_min'),
    _driver('reconnect_max_s', 'longest delay between reconnection attempts, s', 0.01, 600.0,
            name='reconnect_backoff_max'),
    _driver('start_enabled', 'accept commands from the start (else wait for fma/enable)',
            read_only=True),
)


class DriverNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._closed = False
        try:
            self.parameters = NodeParameters(self, PARAMETERS, check=self._problems,
                                             apply=self._apply_parameters, strict=True)
            settings, config = self._settings(self.parameters.values)
        except (ParameterError, ConfigurationError) as error:
            super().destroy_node()
            raise ConfigurationError(str(error)) from None
        values = self.parameters.values
        self.backend = create_backend(settings)
        self.core = DriverCore(self.backend, config, logger=self.get_logger(),
                               command_clock=self._command_seconds,
                               stamp_clock=self._ros_seconds)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        self.state_publisher = self.create_publisher(JointState, 'fma/state', 10)
        self.diagnostics_publisher = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.command_subscription = self.create_subscription(
            JointState, 'fma/command', self._guarded(self._on_command), 10
        )
        self.vent_service = self.create_service(
            Trigger, 'fma/vent', self._guarded_service(self._on_vent)
        )
        self.enable_service = self.create_service(
            SetBool, 'fma/enable', self._guarded_service(self._on_enable)
        )
        self.core.start(time.monotonic())
        self.control_timer = self.create_timer(
            1.0 / values['loop_rate'], self._guarded(self._on_control), clock=self._steady
        )
        self.state_timer = self.create_timer(
            1.0 / values['state_rate'], self._guarded(self._on_state), clock=self._steady
        )
        self.diagnostics_timer = self.create_timer(
            1.0 / values['diagnostics_rate'], self._guarded(self._on_diagnostics),
            clock=self._steady
        )

    def _command_seconds(self) -> float | None:
        """The clock of the command time-out: ROS time with ``use_sim_time`` (None until the
        first ``/clock``), else the steady clock the rest of the driver runs on."""
        clock = self.get_clock()
        if not clock.ros_time_is_active:
            return time.monotonic()
        nanoseconds = clock.now().nanoseconds
        return None if nanoseconds == 0 else nanoseconds / 1e9

    def _ros_seconds(self) -> float | None:
        """The ROS clock, on which header stamps are made (None while it reads 0)."""
        nanoseconds = self.get_clock().now().nanoseconds
        return None if nanoseconds == 0 else nanoseconds / 1e9

    # ---- parameters ----------------------------------------------------------------------

    @staticmethod
    def _settings(values: Mapping[str, Any]) -> tuple[BackendSettings, DriverConfig]:
        settings = build_config(BackendSettings, PARAMETERS, values)
        settings.link_timeout = values['link_timeout']
        board = settings.sim_board
        board.over_pressure_pa = max(board.over_pressure_pa, 1.1 * board.max_setpoint_pa)
        config = build_config(DriverConfig, PARAMETERS, values)
        try:
            board.validate()
            config.validate()
        except ValueError as error:
            raise ConfigurationError(str(error)) from None
        return settings, config

    def _problems(self, values: Mapping[str, Any]) -> list[str]:
        """What the driver cannot run with (beyond each parameter's own range)."""
        try:
            self._settings(values)
        except ConfigurationError as error:
            return [str(error)]
        return []

    def _apply_parameters(self, changed: Mapping[str, Any]) -> None:
        settings, config = self._settings(self.parameters.values)
        self.core.reconfigure(config)
        if hasattr(self.backend, 'link_timeout'):
            self.backend.link_timeout = config.link_timeout_s
        board = getattr(self.backend, 'config', None)
        if isinstance(board, BoardConfig):
            pneumatics = settings.sim_board.pneumatics
            board.pneumatics.time_constant_s = pneumatics.time_constant_s
            board.pneumatics.supply_pressure_pa = pneumatics.supply_pressure_pa
            board.pneumatics.vent_rate_pa_per_s = pneumatics.vent_rate_pa_per_s

    # ---- callbacks -----------------------------------------------------------------------

    def _guarded(self, callback: Callable[..., None]) -> Callable[..., None]:
        @functools.wraps(callback)
        def guarded(*args: Any) -> None:
            try:
                callback(*args)
            except Exception as error:
                self.core.fault(error, time.monotonic())

        return guarded

    def _guarded_service(self, callback: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
        @functools.wraps(callback)
        def guarded(request: Any, response: Any) -> Any:
            try:
                return callback(request, response)
            except Exception as error:
                self.core.fault(error, time.monotonic())
                response.success = False
                response.message = f'error: {error}'
                return response

        return guarded

    def _on_command(self, message: JointState) -> None:
        stamp_ns = stamp_to_ns(message.header.stamp)
        self.core.handle_command(list(message.name), list(message.effort), time.monotonic(),
                                 stamp_ns / 1e9 if stamp_ns else None)

    def _on_control(self) -> None:
        self.core.step(time.monotonic())

    def _on_state(self) -> None:
        state = self.core.fresh_state(time.monotonic())
        if state is None:
            return
        message = JointState()
        message.header.stamp = self.get_clock().now().to_msg()
        message.name = list(CHAMBER_NAMES)
        message.effort = [float(p) for p in state.pressures_pa]
        self.state_publisher.publish(message)

    def _on_vent(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        confirmed = self.core.vent('vent service', time.monotonic())
        response.success = confirmed
        response.message = (
            'vented' if confirmed else f'vent not confirmed (link {self.core.link.value})'
        )
        return response

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        confirmed = self.core.set_enabled(bool(request.data), time.monotonic())
        response.success = True
        if request.data:
            response.message = 'enabled: accepting commands'
        elif confirmed:
            response.message = 'disabled: vented, holding vented'
        else:
            response.message = (
                f'disabled: holding vented (vent not confirmed, link {self.core.link.value})'
            )
        return response

    def _on_diagnostics(self) -> None:
        snapshot = self.core.diagnostics(time.monotonic())
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        status = diagnostic_status(snapshot, f'{self.get_name()}: valve board')
        sim_time = self.get_clock().ros_time_is_active
        status.values.append(KeyValue(key='command_clock',
                                      value='ROS time (use_sim_time)' if sim_time else 'steady'))
        array.status = [status]
        self.diagnostics_publisher.publish(array)

    # ---- shutdown ------------------------------------------------------------------------

    def close(self) -> None:
        """Vent and release the board (idempotent); runs before the node goes away."""
        if self._closed:
            return
        self._closed = True
        core = getattr(self, 'core', None)
        if core is not None:
            try:
                core.shutdown()
            except Exception as error:
                self.get_logger().error(f'shutdown vent failed: {error}')

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def _format(value: Any) -> str:
    if isinstance(value, float):
        return 'nan' if math.isnan(value) else f'{value:.6g}'
    return str(value)


def diagnostic_status(snapshot: DriverDiagnostics, name: str) -> DiagnosticStatus:
    """/diagnostics entry: level from the link and the board's alarms, every count as a value."""
    status = DiagnosticStatus(name=name, hardware_id=snapshot.hardware_id)
    if snapshot.link_state != LinkState.READY.value:
        status.level = DiagnosticStatus.ERROR
        status.message = f'link {snapshot.link_state}: {snapshot.last_error or "connecting"}'
    elif snapshot.board_flags:
        status.level = DiagnosticStatus.WARN
        status.message = f'board alarm: {describe_flags(snapshot.board_flags)}'
    else:
        status.level = DiagnosticStatus.OK
        status.message = 'link ready'
    if snapshot.link_state == LinkState.READY.value:
        status.message += f'; {snapshot.activity}'
    elif not snapshot.enabled:
        status.message += '; disabled'
    values = {
        'backend': snapshot.backend,
        'link_state': snapshot.link_state,
        'enabled': snapshot.enabled,
        'holding_vented': snapshot.holding_vented or '',
        'activity': snapshot.activity,
        'firmware': snapshot.firmware,
        'board_max_pa': snapshot.board_max_pa,
        'effective_max_pa': snapshot.effective_max_pa,
        'loop_rate_hz': snapshot.loop_rate_hz,
        'state_age_s': '' if snapshot.state_age_s is None else snapshot.state_age_s,
        'board_flags': describe_flags(snapshot.board_flags),
        'last_error': snapshot.last_error,
        'last_rejection': snapshot.last_rejection,
        'last_ignored': snapshot.last_ignored,
    }
    values.update(sorted(snapshot.counts.items()))
    for i, chamber in enumerate(CHAMBER_NAMES):
        if snapshot.pressures_pa is not None:
            values[f'pressure_pa.{chamber}'] = float(snapshot.pressures_pa[i])
        values[f'setpoint_pa.{chamber}'] = float(snapshot.setpoints_pa[i])
    status.values = [KeyValue(key=key, value=_format(value)) for key, value in values.items()]
    return status


def main(args: list[str] | None = None) -> int:
    try:
        run_node(DriverNode, args)
    except ConfigurationError as error:
        get_logger(NODE_NAME).error(f'cannot start: {error}')
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
