"""The driver node in-process (ros_graph): sim, serial on a pty, CAN on a virtual bus."""

from __future__ import annotations

from collections.abc import Callable
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from fma_gripper_driver.driver_core import LinkState
from fma_gripper_driver.driver_node import ConfigurationError, DriverNode
from fma_gripper_driver.emulator.fake_board import Misbehaviour
from fma_gripper_driver.protocol.serial import InfoRequest, Vent
from grasp_common.chambers import CHAMBER_NAMES

FAST = {'max_rate_pa_per_s': 1e7, 'diagnostics_rate': 10.0}


def _start(ros_graph, **parameters) -> DriverNode:
    overrides = [Parameter(name, value=value) for name, value in {**FAST, **parameters}.items()]
    return ros_graph.add_node(DriverNode, parameter_overrides=overrides)


def _command(pressures: dict[str, float]) -> JointState:
    message = JointState()
    message.name = list(pressures)
    message.effort = [float(p) for p in pressures.values()]
    return message


def _drive(publisher, message, until: Callable[[], object], timeout: float = 8.0):
    """Publish ``message`` every 50 ms (as a supervisor would) until ``until()`` holds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        publisher.publish(message)
        value = until()
        if value:
            return value
        time.sleep(0.05)
    raise TimeoutError(f'condition not met within {timeout} s')


def _wait_until_steady(read: Callable[[], object], quiet_s: float = 0.3,
                       timeout: float = 5.0) -> None:
    """Wait until ``read()`` has not changed for ``quiet_s`` seconds."""
    deadline = time.monotonic() + timeout
    last, since = read(), time.monotonic()
    while time.monotonic() < deadline:
        time.sleep(0.02)
        value = read()
        if value != last:
            last, since = value, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
    raise TimeoutError(f'still changing after {timeout} s')


def _values(array: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in array.status[0].values}


def _latest(recorder):
    return recorder.messages[-1] if recorder.messages else None


def test_sim_publishes_state_and_follows_commands(ros_graph):
    states = ros_graph.record(JointState, '/fma/state')
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    _start(ros_graph, backend='sim', time_constant=0.05)
    first = states.wait_for(1, timeout=10.0)[0]
    assert list(first.name) == list(CHAMBER_NAMES)
    assert list(first.effort) == [0.0] * 9  # vented at start-up
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    command = _command({'finger1_a': 120_000.0, 'finger3_c': 40_000.0})
    _drive(publisher, command, lambda: (s := _latest(states)) and s.effort[0] > 118_000.0)
    latest = _latest(states)
    assert latest.effort[8] == pytest.approx(40_000.0, rel=0.02)
    assert max(latest.effort[1:8]) == 0.0
    status = diagnostics.wait_for(1, timeout=5.0)[-1].status[0]
    assert status.name == 'driver: valve board'
    values = _values(diagnostics.messages[-1])
    assert values['link_state'] == 'ready'
    assert values['backend'] == 'sim'
    assert float(values['loop_rate_hz']) > 0
    assert 'pressure_pa.finger1_a' in values


def test_bad_commands_are_rejected_counted_and_survived(ros_graph):
    states = ros_graph.record(JointState, '/fma/state')
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    node = _start(ros_graph, backend='sim')
    states.wait_for(1, timeout=10.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    bad = [
        _command({'finger1_a': float('nan')}),
        _command({'finger1_a': float('inf')}),
        _command({'thumb_a': 1000.0}),
        JointState(name=['finger1_a', 'finger1_b'], effort=[1000.0]),
        JointState(name=['finger1_a', 'finger1_a'], effort=[1000.0, 2000.0]),
        JointState(),
    ]
    for message in bad:
        publisher.publish(message)
    found = diagnostics.wait_for(
        1, timeout=5.0, predicate=lambda m: _values(m).get('rejected_commands') == str(len(bad))
    )
    assert 'names no chamber' in _values(found[-1])['last_rejection']
    count = len(states.messages)
    states.wait_for(count + 5, timeout=5.0)  # still alive and publishing
    assert node.core.counts['exceptions'] == 0
    assert not node.core.target.any()


def test_vent_and_enable_services(ros_graph):
    states = ros_graph.record(JointState, '/fma/state')
    node = _start(ros_graph, backend='sim', time_constant=0.05)
    states.wait_for(1, timeout=10.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    command = _command({'finger2_b': 80_000.0})
    _drive(publisher, command, lambda: (s := _latest(states)) and s.effort[4] > 70_000.0)

    response = ros_graph.call(Trigger, '/fma/vent', Trigger.Request())
    assert response.success and response.message == 'vented'
    assert not node.core.target.any()

    response = ros_graph.call(SetBool, '/fma/enable', SetBool.Request(data=False))
    assert response.success and 'holding vented' in response.message
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:  # commands while disabled change nothing
        publisher.publish(command)
        time.sleep(0.05)
    assert max(_latest(states).effort) < 1000.0
    assert node.core.counts['ignored_commands'] > 0

    response = ros_graph.call(SetBool, '/fma/enable', SetBool.Request(data=True))
    assert response.success
    _drive(publisher, command, lambda: (s := _latest(states)) and s.effort[4] > 70_000.0)


def test_diagnostics_say_accepting_commands_once_enabled_again(ros_graph):
    """After ``fma/enable true`` the driver is vented and accepts commands: /diagnostics said
    ``holding vented (disabled)`` until a command arrived (issue 15)."""
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    _start(ros_graph, backend='sim', start_enabled=False)

    def message(m):
        return m.status[0].message

    first = diagnostics.wait_for(1, timeout=10.0)[0]
    assert message(first) == ('link ready; disabled: holding vented, commands ignored until '
                              'fma/enable true')
    assert _values(first)['enabled'] == 'False'
    response = ros_graph.call(SetBool, '/fma/enable', SetBool.Request(data=True))
    assert response.success and response.message == 'enabled: accepting commands'
    seen = len(diagnostics.messages)
    after = diagnostics.wait_for(seen + 2, timeout=5.0)[-1]  # certainly published after it
    assert message(after) == 'link ready; vented (start-up), accepting commands: waiting for one'
    assert _values(after)['enabled'] == 'True'

    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    _drive(publisher, _command({'finger1_a': 20_000.0}),
           lambda: message(diagnostics.messages[-1]) == 'link ready; accepting commands')
    ros_graph.call(SetBool, '/fma/enable', SetBool.Request(data=False))
    seen = len(diagnostics.messages)
    after = diagnostics.wait_for(seen + 2, timeout=5.0)[-1]
    assert message(after).startswith('link ready; disabled: holding vented')
    ros_graph.call(SetBool, '/fma/enable', SetBool.Request(data=True))
    seen = len(diagnostics.messages)
    after = diagnostics.wait_for(seen + 2, timeout=5.0)[-1]
    assert message(after) == 'link ready; vented (re-enabled), accepting commands: waiting for one'
    assert _values(after)['activity'] == 'vented (re-enabled), accepting commands: waiting for one'


def test_command_timeout_vents(ros_graph):
    states = ros_graph.record(JointState, '/fma/state')
    node = _start(ros_graph, backend='sim', command_timeout=0.3, time_constant=0.05)
    states.wait_for(1, timeout=10.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    _drive(
        publisher,
        _command({'finger1_c': 60_000.0}),
        lambda: (s := _latest(states)) and s.effort[2] > 55_000.0,
    )
    stopped = time.monotonic()
    count = len(states.messages)
    states.wait_for(count + 1, timeout=3.0, predicate=lambda m: max(m.effort) == 0.0)
    assert time.monotonic() - stopped < 2.0
    assert node.core.counts['command_timeouts'] == 1
    assert node.core.holding_vented == 'command timeout'


def test_a_command_stamped_longer_ago_than_the_timeout_is_ignored(ros_graph):
    """The stamp is judged on the node's ROS clock: a command of a frame 1.5 s old (a
    reliable message queued while the network was down) is ignored and counted on
    /diagnostics; a command of a frame 0.1 s old is taken."""
    states = ros_graph.record(JointState, '/fma/state')
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    node = _start(ros_graph, backend='sim', command_timeout=1.0, time_constant=0.05)
    states.wait_for(1, timeout=10.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)

    def stamped(age_s: float) -> JointState:
        message = _command({'finger2_b': 70_000.0})
        now_ns = node.get_clock().now().nanoseconds
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(
            now_ns - int(age_s * 1e9), 1_000_000_000)
        return message

    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        publisher.publish(stamped(1.5))
        time.sleep(0.05)
    latest = diagnostics.wait_for(1, timeout=5.0, predicate=lambda m: int(
        _values(m).get('stale_commands', '0')) >= 10)[-1]
    assert _values(latest)['last_ignored'].startswith('its stamp is 1.5')
    assert max(_latest(states).effort) == 0.0 and node.core.counts['accepted_commands'] == 0
    deadline = time.monotonic() + 8.0
    while not ((s := _latest(states)) and s.effort[4] > 65_000.0):
        assert time.monotonic() < deadline, 'the fresh command was not taken'
        publisher.publish(stamped(0.1))
        time.sleep(0.05)
    assert node.core.counts['unstamped_commands'] == 0


def test_an_exception_in_the_loop_vents(ros_graph):
    states = ros_graph.record(JointState, '/fma/state')
    node = _start(ros_graph, backend='sim', time_constant=0.05)
    states.wait_for(1, timeout=10.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    _drive(
        publisher,
        _command({'finger1_a': 60_000.0}),
        lambda: (s := _latest(states)) and s.effort[0] > 55_000.0,
    )
    limiter = node.core.limiter
    original = limiter.step
    calls = []

    def broken_once(target, dt):
        calls.append(dt)
        if len(calls) == 1:
            raise RuntimeError('injected fault')
        return original(target, dt)

    limiter.step = broken_once
    count = len(states.messages)
    states.wait_for(count + 1, timeout=3.0, predicate=lambda m: max(m.effort) == 0.0)
    assert node.core.counts['exceptions'] == 1
    assert 'injected fault' in node.core.last_error
    assert node.backend.board.vented


def test_parameters_are_validated_at_run_time(ros_graph):
    node = _start(ros_graph, backend='sim', max_pressure_pa=200_000)  # an int is fine
    assert node.core.config.max_pressure_pa == 200_000.0
    for name, value in [
        ('max_pressure_pa', -1.0),
        ('command_timeout', 0.0),
        ('backend', 'serial'),  # read-only: needs a restart
        ('reconnect_backoff_min', 10.0),  # above the maximum (5 s)
    ]:
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful, name
        assert result.reason
    assert node.core.config.max_pressure_pa == 200_000.0
    assert node.set_parameters([Parameter('max_pressure_pa', value=100_000.0)])[0].successful
    node.core.handle_command(['finger1_a'], [150_000.0], time.monotonic())
    assert node.core.target[0] == 100_000.0
    assert node.set_parameters([Parameter('time_constant', value=0.5)])[0].successful
    assert node.backend.config.pneumatics.time_constant_s == 0.5


@pytest.mark.parametrize(
    ('name', 'value', 'message'),
    [
        ('backend', 'seral', "backend must be one of sim, serial, can, got 'seral'"),
        ('max_pressure_pa', -5.0, "parameter 'max_pressure_pa'"),
        ('heartbeat_period', 1.0, "parameter 'heartbeat_period'"),
    ],
)
def test_a_wrong_start_parameter_is_one_clear_error(ros_graph, name, value, message):
    with pytest.raises(ConfigurationError, match=message.replace('(', r'\(')):
        _start(ros_graph, **{name: value})


# ---- serial on a pty -------------------------------------------------------------------------


def test_serial_setpoints_reach_the_board_and_state_comes_back(pty_board, ros_graph):
    board = pty_board()
    states = ros_graph.record(JointState, '/fma/state')
    node = _start(ros_graph, backend='serial', port=board.port)
    states.wait_for(1, timeout=10.0)
    assert isinstance(board.emulator.received[0], InfoRequest)
    assert isinstance(board.emulator.received[1], Vent)  # vented at start-up
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    _drive(
        publisher,
        _command({'finger2_a': 90_000.0, 'finger2_c': 300_000.0}),  # 300 kPa: clamped
        lambda: (s := _latest(states)) and s.effort[3] > 85_000.0,
    )
    assert board.emulator.core.setpoints[3] == 90_000.0
    assert board.emulator.core.setpoints[5] == 250_000.0
    assert node.core.counts['clamped_values'] > 0


def test_serial_garbage_and_bad_checksums_are_survived_and_counted(pty_board, ros_graph):
    board = pty_board(Misbehaviour(garbage=0.5, corrupt_checksums=0.1), seed=6)
    states = ros_graph.record(JointState, '/fma/state')
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    _start(ros_graph, backend='serial', port=board.port)
    states.wait_for(1, timeout=10.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    _drive(
        publisher,
        _command({'finger3_a': 70_000.0}),
        lambda: (s := _latest(states)) and s.effort[6] > 65_000.0,
    )

    def counted(message):
        values = _values(message)
        return (
            values['link_state'] == 'ready'
            and int(values['checksum_errors']) > 0
            and int(values['garbage_bytes']) > 0
        )

    values = _values(diagnostics.wait_for(1, timeout=5.0, predicate=counted)[-1])
    assert int(values.get('link_lost', '0')) == 0  # survived: never lost the link


def test_serial_unplug_is_reconnected_and_vented_before_commands(pty_board, ros_graph, wait_until):
    board = pty_board()
    states = ros_graph.record(JointState, '/fma/state')
    node = _start(ros_graph, backend='serial', port=board.port, reconnect_backoff_min=0.1)
    states.wait_for(1, timeout=10.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    command = _command({'finger1_b': 50_000.0})
    _drive(publisher, command, lambda: board.emulator.core.setpoints[1] == 50_000.0)

    before = len(board.emulator.received)
    board.disconnect(duration=0.6)
    wait_until(lambda: node.core.link is LinkState.DISCONNECTED, timeout=3.0)
    assert 'device reports readiness to read' in node.core.last_error or 'Errno 5' in (
        node.core.last_error
    )
    assert not node.core.handle_command(['finger1_b'], [50_000.0], time.monotonic())
    wait_until(lambda: node.core.link is LinkState.READY, timeout=5.0)
    assert board.connections == 2
    after = list(board.emulator.received)[before:]
    assert isinstance(after[0], InfoRequest)
    assert isinstance(after[1], Vent)  # the safe state first
    assert node.core.counts['link_lost'] == 1
    assert not node.core.target.any()  # the old command is not replayed
    _drive(publisher, command, lambda: board.emulator.core.setpoints[1] == 50_000.0)


def test_a_stalled_executor_lets_the_board_vent_and_the_driver_then_holds_vented(
    pty_board, ros_graph, wait_until
):
    """A callback that blocks the executor stalls the control loop: the heartbeat stops too."""
    board = pty_board()
    node = _start(ros_graph, backend='serial', port=board.port, command_timeout=5.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    core = board.emulator.core
    _drive(publisher, _command({'finger1_a': 50_000.0}), lambda: core.setpoints[0] == 50_000.0)
    # A command still in flight would be taken after the stall and re-inflate, as a fresh
    # command should: let the last ones arrive before stalling.
    _wait_until_steady(lambda: node.core.counts['accepted_commands'])

    def stall() -> None:
        timer.cancel()
        time.sleep(1.2)

    timer = ros_graph.helper.create_timer(0.01, stall)
    wait_until(lambda: core.watchdog_tripped, timeout=3.0)
    # The trip is counted before the driver vents: wait for the vent too (the loop's thread).
    wait_until(lambda: node.core.counts['board_watchdog_trips'] == 1
               and node.core.holding_vented == 'board watchdog', timeout=3.0)
    assert node.core.counts['board_watchdog_trips'] == 1
    assert not node.core.target.any()
    assert core.vented and not core.setpoints.any()


# ---- CAN on python-can's virtual bus ---------------------------------------------------------


def test_can_setpoints_reach_the_board_and_state_comes_back(can_board, can_channel, ros_graph):
    board = can_board()
    states = ros_graph.record(JointState, '/fma/state')
    _start(ros_graph, backend='can', can_interface='virtual', can_channel=can_channel)
    states.wait_for(1, timeout=10.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher)
    _drive(
        publisher,
        _command({'finger2_b': 45_000.0}),
        lambda: (s := _latest(states)) and s.effort[4] > 40_000.0,
    )
    assert board.emulator.core.setpoints[4] == 45_000.0
    assert np.count_nonzero(board.emulator.core.setpoints) == 1
