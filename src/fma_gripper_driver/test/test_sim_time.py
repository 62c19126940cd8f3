"""The installed driver with ``use_sim_time``: the command time-out runs on /clock (issue 15).

A bag replayed on its own clock, slower or paused, stops the commands in wall time but not in
sim time: the driver must not vent a command that is fresh in ROS time, while its link to the
board (heartbeat, state, link time-out) keeps running on steady time.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from sensor_msgs.msg import JointState

pytestmark = pytest.mark.integration

TIMEOUT_S = 0.5



def _values(array: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in array.status[0].values}


def _sim_time_driver(node_processes, ros_graph):
    """A sim driver on /clock; its /fma/state and /diagnostics recorded, a command publisher."""
    states = ros_graph.record(JointState, '/fma/state')
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    node_processes.start('fma_gripper_driver', 'driver', parameters={
        'backend': 'sim', 'use_sim_time': True, 'command_timeout': TIMEOUT_S,
        'time_constant': 0.05, 'max_rate_pa_per_s': 1e7, 'diagnostics_rate': 10.0})
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher, timeout=20.0)
    return states, diagnostics, publisher


def test_a_paused_clock_holds_the_command_and_sim_time_trips_the_timeout(
        node_processes, ros_graph, sim_clock):
    states, diagnostics, publisher = _sim_time_driver(node_processes, ros_graph)
    command = JointState(name=['finger1_a'], effort=[60_000.0])

    # no /clock yet: ROS time does not run, a command would never time out: it is ignored
    publisher.publish(command)
    first = diagnostics.wait_for(1, timeout=10.0, predicate=lambda m: _values(m).get(
        'ignored_commands') == '1')[-1]
    assert _values(first)['command_clock'] == 'ROS time (use_sim_time)'

    sim_clock.start()
    ros_graph.wait_for_subscribers(sim_clock.publisher, timeout=10.0)
    deadline = time.monotonic() + 10.0
    while not (states.messages and states.messages[-1].effort[0] > 55_000.0):
        assert time.monotonic() < deadline, 'the command did not take once /clock ran'
        publisher.publish(command)  # the first ones may come before the driver's first /clock
        time.sleep(0.05)
    # paused: the last command is TIMEOUT_S old in sim time only after sim time moves on
    states_before = len(states.messages)
    time.sleep(4 * TIMEOUT_S)
    count = len(diagnostics.messages)
    latest = diagnostics.wait_for(count + 1, timeout=5.0)[-1]
    values = _values(latest)
    assert values.get('command_timeouts', '0') == '0', values
    assert values['link_state'] == 'ready' and values['activity'] == 'accepting commands'
    assert values.get('board_watchdog_trips', '0') == '0'
    assert states.messages[-1].effort[0] > 55_000.0  # still inflated
    # fma/state (50 Hz) runs on steady time while /clock is paused
    assert len(states.messages) - states_before > 20

    sim_clock.advance(0.6 * TIMEOUT_S)  # not yet
    time.sleep(0.5)
    count = len(diagnostics.messages)
    assert _values(diagnostics.wait_for(count + 1, timeout=5.0)[-1]).get(
        'command_timeouts', '0') == '0'
    sim_clock.set_rate(0.25)  # a slow replay: 0.2 s of sim time take 0.8 s
    tripped = diagnostics.wait_for(1, timeout=10.0, predicate=lambda m: _values(m).get(
        'command_timeouts') == '1')[-1]
    assert _values(tripped)['holding_vented'] == 'command timeout'
    count = len(states.messages)
    states.wait_for(count + 1, timeout=5.0, predicate=lambda m: m.effort[0] < 1000.0)


def test_command_stamps_are_judged_on_the_sim_clock(node_processes, ros_graph, sim_clock):
    """With use_sim_time the stamps of a replay are bag time: a command stamped with the
    paused /clock stays fresh however long the pause lasts in wall time; once /clock has
    moved more than command_timeout past a stamp, a command with it is ignored."""
    states, diagnostics, publisher = _sim_time_driver(node_processes, ros_graph)
    sim_clock.start()
    ros_graph.wait_for_subscribers(sim_clock.publisher, timeout=10.0)
    frame_ns = sim_clock.now_ns()  # the stamp of "the frame" (100 s, /clock paused)

    def command(pressure: float) -> JointState:
        message = JointState(name=['finger1_a'], effort=[pressure])
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(frame_ns, 10**9)
        return message

    deadline = time.monotonic() + 10.0
    while not (states.messages and states.messages[-1].effort[0] > 55_000.0):
        assert time.monotonic() < deadline, 'a command of the current sim time was not taken'
        publisher.publish(command(60_000.0))
        time.sleep(0.05)
    time.sleep(4 * TIMEOUT_S)  # wall time passes, sim time does not: still fresh
    publisher.publish(command(40_000.0))
    deadline = time.monotonic() + 5.0
    while not 39_000.0 < states.messages[-1].effort[0] < 41_000.0:
        assert time.monotonic() < deadline, 'a command of the paused frame was not taken'
        time.sleep(0.02)
    sim_clock.advance(2 * TIMEOUT_S)  # now the stamp is 1.0 s old in sim time
    # /clock and the command are two topics: the command must not overtake the clock.
    # /fma/state is stamped with the driver's ROS clock: once one carries the new time, the
    # driver has seen it.
    moved_ns = frame_ns + int(2 * TIMEOUT_S * 1e9)
    states.wait_for(1, timeout=5.0, predicate=lambda m: (
        m.header.stamp.sec * 10**9 + m.header.stamp.nanosec >= moved_ns))
    since = len(states.messages)
    deadline = time.monotonic() + 5.0
    while True:
        publisher.publish(command(60_000.0))
        values = _values(diagnostics.wait_for(len(diagnostics.messages) + 1, timeout=5.0)[-1])
        if int(values.get('stale_commands', '0')) > 0:
            break
        assert time.monotonic() < deadline, values
    assert values['last_ignored'].startswith('its stamp is 1.0'), values
    time.sleep(0.5)
    assert max(m.effort[0] for m in states.messages[since:]) < 45_000.0  # no stale 60 kPa
