"""The ``driver`` node: a thin ROS shell around :class:`~fma_gripper_driver.driver_core.DriverCore`.

Topics: ``fma/command`` (in), ``fma/state`` and ``/diagnostics`` (out); services ``fma/vent``
and ``fma/enable``. Every callback is guarded: an exception vents the board and is logged,
it never reaches the executor. Destroying the node (also after SIGINT/SIGTERM, which rclpy
turns into a context shutdown) vents and waits for the board's confirmation before the
process exits.
"""

from __future__ import annotations

from collections.abc import Callable
import functools
import math
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.parameter import Parameter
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
from fma_gripper_driver.pneumatics import PneumaticConfig
from fma_gripper_driver.protocol.flags import describe_flags
from grasp_common.chambers import CHAMBER_NAMES
from grasp_runtime import run_node

NODE_NAME = 'driver'


class ConfigurationError(Exception):
    """A parameter the node cannot start with; the message names it and says why."""


# name: (default, description, (low, high) or None, read_only)
PARAMETERS: dict[str, tuple[Any, str, tuple[float, float] | None, bool]] = {
    'backend': ('sim', 'valve board backend: sim, serial or can', None, True),
    'port': (
        '/dev/ttyUSB0',
        'serial port as a pyserial URL: /dev/ttyUSB0, a pty path, socket://host:port, loop://',
        None,
        True,
    ),
    'baudrate': (115200, 'serial baud rate (8N1)', (1200, 4_000_000), True),
    'can_interface': ('socketcan', 'python-can interface (socketcan, virtual, ...)', None, True),
    'can_channel': ('can0', 'python-can channel (can0, vcan0, a virtual bus name)', None, True),
    'can_bitrate': (500_000, 'CAN bit rate (ignored by virtual buses)', (10_000, 1_000_000), True),
    'max_pressure_pa': (
        250_000.0,
        'set-points are clamped to [0, this] gauge Pa (and to the board limit)',
        (1.0, 1_000_000.0),
        False,
    ),
    'command_timeout': (
        1.0,
        'vent when no command has arrived for this many seconds',
        (0.05, 3600.0),
        False,
    ),
    'state_rate': (50.0, 'rate of fma/state, Hz', (1.0, 1000.0), True),
    'loop_rate': (50.0, 'rate of the control loop that sends set-points, Hz', (1.0, 1000.0), True),
    'diagnostics_rate': (2.0, 'rate of /diagnostics, Hz', (0.1, 100.0), True),
    'max_rate_pa_per_s': (
        500_000.0,
        'largest change of a set-point per second (venting is not limited)',
        (1.0, 100_000_000.0),
        False,
    ),
    'time_constant': (
        0.15,
        'sim backend: first-order time constant of a chamber, s',
        (0.001, 60.0),
        False,
    ),
    'supply_pressure_pa': (
        300_000.0,
        'sim backend: supply pressure, the most a chamber can reach, Pa',
        (1.0, 10_000_000.0),
        False,
    ),
    'vent_rate_pa_per_s': (
        1_000_000.0,
        'sim backend: pressure drop of a vented chamber, Pa/s',
        (1.0, 1_000_000_000.0),
        False,
    ),
    'board_max_pa': (
        250_000,
        'sim backend: the simulated board refuses set-points above this, Pa',
        (1, 10_000_000),
        True,
    ),
    'heartbeat_period': (
        0.1,
        'serial/can: send a heartbeat when nothing else was sent for this long, s '
        '(the board vents after 0.5 s without one)',
        (0.01, 0.4),
        True,
    ),
    'ack_timeout': (
        0.1, 'serial: wait this long for an ACK before resending, s', (0.005, 2.0), True
    ),
    'max_retries': (3, 'serial: resends before the link counts as lost', (0, 20), True),
    'link_timeout': (
        0.5,
        'the link counts as lost when the board has sent no state for this long, s',
        (0.05, 10.0),
        False,
    ),
    'reconnect_backoff_min': (
        0.2,
        'first delay between reconnection attempts, s (doubles up to the maximum)',
        (0.01, 60.0),
        False,
    ),
    'reconnect_backoff_max': (
        5.0, 'longest delay between reconnection attempts, s', (0.01, 600.0), False
    ),
    'start_enabled': (
        True, 'accept commands from the start (else wait for fma/enable)', None, True
    ),
}


def _descriptor(name: str) -> ParameterDescriptor:
    default, description, bounds, read_only = PARAMETERS[name]
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if bounds is not None:
        if isinstance(default, float):
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(bounds[0]), to_value=float(bounds[1]), step=0.0)
            ]
        else:
            descriptor.integer_range = [
                IntegerRange(from_value=int(bounds[0]), to_value=int(bounds[1]), step=1)
            ]
    return descriptor


class DriverNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._closed = False
        self._accept_integer_overrides()
        try:
            values = self._declare_all()
            settings, config = self._settings(values)
        except ConfigurationError:
            super().destroy_node()
            raise
        self.backend = create_backend(settings)
        self.core = DriverCore(self.backend, config, logger=self.get_logger())
        self.add_on_set_parameters_callback(self._on_set_parameters)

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
            1.0 / values['loop_rate'], self._guarded(self._on_control)
        )
        self.state_timer = self.create_timer(
            1.0 / values['state_rate'], self._guarded(self._on_state)
        )
        self.diagnostics_timer = self.create_timer(
            1.0 / values['diagnostics_rate'], self._guarded(self._on_diagnostics)
        )

    # ---- parameters ----------------------------------------------------------------------

    def _accept_integer_overrides(self) -> None:
        """``-p max_pressure_pa:=200000`` means 200000.0: accept integers for double params."""
        overrides = getattr(self, '_parameter_overrides', None)
        if not isinstance(overrides, dict):
            return
        for name, (default, *_rest) in PARAMETERS.items():
            override = overrides.get(name)
            if (
                isinstance(default, float)
                and override is not None
                and override.type_ == Parameter.Type.INTEGER
            ):
                overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(override.value))

    def _declare_all(self) -> dict[str, Any]:
        values: dict[str, Any] = {}
        for name, (default, *_rest) in PARAMETERS.items():
            try:
                values[name] = self.declare_parameter(name, default, _descriptor(name)).value
            except (
                InvalidParameterValueException,
                InvalidParameterTypeException,
                ParameterException,
            ) as error:
                raise ConfigurationError(f'parameter {name!r}: {error}') from None
        if values['backend'] not in BACKEND_KINDS:
            raise ConfigurationError(
                f'parameter backend is {values["backend"]!r}; use one of {", ".join(BACKEND_KINDS)}'
            )
        return values

    @staticmethod
    def _driver_config(values: dict[str, Any]) -> DriverConfig:
        return DriverConfig(
            max_pressure_pa=values['max_pressure_pa'],
            command_timeout_s=values['command_timeout'],
            max_rate_pa_per_s=values['max_rate_pa_per_s'],
            link_timeout_s=values['link_timeout'],
            reconnect_min_s=values['reconnect_backoff_min'],
            reconnect_max_s=values['reconnect_backoff_max'],
            start_enabled=values['start_enabled'],
        )

    @staticmethod
    def _pneumatic_config(values: dict[str, Any]) -> PneumaticConfig:
        return PneumaticConfig(
            time_constant_s=values['time_constant'],
            supply_pressure_pa=values['supply_pressure_pa'],
            vent_rate_pa_per_s=values['vent_rate_pa_per_s'],
        )

    def _settings(self, values: dict[str, Any]) -> tuple[BackendSettings, DriverConfig]:
        board = BoardConfig(
            pneumatics=self._pneumatic_config(values), max_setpoint_pa=values['board_max_pa']
        )
        board.over_pressure_pa = max(board.over_pressure_pa, 1.1 * values['board_max_pa'])
        config = self._driver_config(values)
        try:
            board.validate()
            config.validate()
        except ValueError as error:
            raise ConfigurationError(str(error)) from None
        settings = BackendSettings(
            kind=values['backend'],
            port=values['port'],
            baudrate=values['baudrate'],
            can_interface=values['can_interface'],
            can_channel=values['can_channel'],
            can_bitrate=values['can_bitrate'],
            ack_timeout=values['ack_timeout'],
            max_retries=values['max_retries'],
            heartbeat_period=values['heartbeat_period'],
            link_timeout=values['link_timeout'],
            sim_board=board,
        )
        return settings, config

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        values = {name: self.get_parameter(name).value for name in PARAMETERS}
        values.update({p.name: p.value for p in parameters if p.name in PARAMETERS})
        config = self._driver_config(values)
        pneumatics = self._pneumatic_config(values)
        try:
            config.validate()
            pneumatics.validate()
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self.core.reconfigure(config)
        if hasattr(self.backend, 'link_timeout'):
            self.backend.link_timeout = config.link_timeout_s
        board = getattr(self.backend, 'config', None)
        if isinstance(board, BoardConfig):
            board.pneumatics.time_constant_s = pneumatics.time_constant_s
            board.pneumatics.supply_pressure_pa = pneumatics.supply_pressure_pa
            board.pneumatics.vent_rate_pa_per_s = pneumatics.vent_rate_pa_per_s
        return SetParametersResult(successful=True)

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
        self.core.handle_command(list(message.name), list(message.effort), time.monotonic())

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
        array.status = [diagnostic_status(snapshot, f'{self.get_name()}: valve board')]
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
    if snapshot.link_state == LinkState.READY.value and snapshot.holding_vented:
        status.message += f'; holding vented ({snapshot.holding_vented})'
    if not snapshot.enabled:
        status.message += '; disabled'
    values = {
        'backend': snapshot.backend,
        'link_state': snapshot.link_state,
        'enabled': snapshot.enabled,
        'holding_vented': snapshot.holding_vented or '',
        'firmware': snapshot.firmware,
        'board_max_pa': snapshot.board_max_pa,
        'effective_max_pa': snapshot.effective_max_pa,
        'loop_rate_hz': snapshot.loop_rate_hz,
        'state_age_s': '' if snapshot.state_age_s is None else snapshot.state_age_s,
        'board_flags': describe_flags(snapshot.board_flags),
        'last_error': snapshot.last_error,
        'last_rejection': snapshot.last_rejection,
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
