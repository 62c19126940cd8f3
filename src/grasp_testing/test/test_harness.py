"""The harness proves itself on its own tiny talker and echo nodes."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import time

import pytest
from std_msgs.msg import String

from grasp_testing.graph import RosTestGraph
from grasp_testing.harness_nodes import Echo, Talker
from grasp_testing.processes import (
    ExecutableNotFoundError,
    installed_executable,
    ros_arguments,
)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie still answers kill(0); it is not running.
    with open(f'/proc/{pid}/stat') as stat:
        return stat.read().split()[2] != 'Z'


def test_session_environment_keeps_dds_local(ros_domain_id):
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert os.environ['ROS_DOMAIN_ID'] == str(ros_domain_id)
    assert 1 <= ros_domain_id <= 101
    profile = os.environ['FASTRTPS_DEFAULT_PROFILES_FILE']
    text = Path(profile).read_text()
    assert '<segment_size>16777216</segment_size>' in text
    assert '<address>127.0.0.1</address>' in text


def test_in_process_talker_reaches_echo(ros_graph):
    ros_graph.add_node(Echo)
    ros_graph.add_node(Talker)
    # The talker publishes on chatter; the echo listens on input: wire them with a
    # publisher of the test's own instead, to prove both directions of the helper.
    echoed = ros_graph.record(String, 'output')
    heard = ros_graph.record(String, 'chatter')
    to_echo = ros_graph.publisher(String, 'input')
    ros_graph.wait_for_subscribers(to_echo)
    to_echo.publish(String(data='ping'))

    assert [m.data for m in echoed.wait_for(1)] == ['ping']
    counts = [int(m.data.split()[1]) for m in heard.wait_for(3)]
    assert counts == sorted(counts) and counts[0] >= 0


def test_graph_tears_down_its_thread_and_context(ros_domain_id):
    graph = RosTestGraph(domain_id=ros_domain_id)
    graph.add_node(Talker)
    thread = graph._thread
    graph.close()
    assert not thread.is_alive()
    assert not graph.context.ok()


def test_wait_for_explains_a_timeout(ros_graph):
    recorder = ros_graph.record(String, 'nobody_publishes_here')
    with pytest.raises(TimeoutError, match='got 0'):
        recorder.wait_for(1, timeout=0.3)


def test_ros_arguments_format():
    args = ros_arguments(
        {'rate_hz': 5.0, 'text': 'hi', 'on': True, 'names': ['a', 'b']},
        params_files=['p.yaml'],
        remappings={'chatter': 'out'},
        node_name='n',
    )
    assert args == [
        '--ros-args', '-r', '__node:=n', '-r', 'chatter:=out', '--params-file', 'p.yaml',
        '-p', 'rate_hz:=5.0', '-p', 'text:=hi', '-p', 'on:=true', '-p', 'names:=[a, b]',
    ]
    assert ros_arguments() == []


def test_missing_executable_says_what_to_do():
    with pytest.raises(ExecutableNotFoundError, match='make build'):
        installed_executable('grasp_testing', 'no_such_executable')


def test_installed_talker_publishes_with_its_parameters(node_processes, ros_graph):
    heard = ros_graph.record(String, 'chatter')
    talker = node_processes.start(
        'grasp_testing', 'talker', parameters={'text': 'from-process', 'rate_hz': 50.0}
    )
    messages = heard.wait_for(3, timeout=20.0)
    assert all(m.data.startswith('from-process ') for m in messages)
    code = talker.stop()
    assert code == 0, talker.output()
    assert not _alive(talker.pid)


@pytest.mark.parametrize('how', ['twice', 'repeatedly', 'SIGTERM then SIGINT'])
def test_a_node_stopping_survives_more_signals_and_exits_0(node_processes, ros_graph, how):
    """ros2 launch without a terminal forwards Ctrl-C: every node gets SIGINT twice. The
    second one used to raise KeyboardInterrupt in destroy_node (exit -2)."""
    heard = ros_graph.record(String, 'chatter')
    talker = node_processes.start('grasp_testing', 'talker', parameters={'rate_hz': 200.0})
    heard.wait_for(3, timeout=20.0)
    if how == 'repeatedly':
        code, sent = talker.signal_until_exit(signal.SIGINT)
        assert sent >= 2
    else:
        first, second = ((signal.SIGTERM, signal.SIGINT) if how.startswith('SIGTERM')
                         else (signal.SIGINT, signal.SIGINT))
        talker.signal_group(first)
        time.sleep(0.01)
        talker.signal_group(second)
        code = talker.process.wait(timeout=10.0)
    output = talker.output()
    assert code == 0, output
    assert 'Traceback' not in output and 'KeyboardInterrupt' not in output


def test_one_sigint_while_messages_pour_in_is_a_clean_stop(node_processes, ros_graph):
    """One Ctrl-C could land inside a message conversion in take_message, which pybind11
    reports as RuntimeError (the supervisor exited 1, one launch shutdown in three)."""
    heard = ros_graph.record(String, 'output')
    publisher = ros_graph.publisher(String, 'input')
    text = 'x' * 1_000_000  # the echo spends its time taking (in C++) such messages
    for attempt in range(3):
        echo = node_processes.start('grasp_testing', 'echo')
        ros_graph.wait_for_subscribers(publisher, timeout=20.0)
        count = len(heard.messages)
        deadline = time.monotonic() + 10.0
        while len(heard.messages) < count + 50 and time.monotonic() < deadline:
            for _ in range(20):
                publisher.publish(String(data=text))
            time.sleep(0.002)
        assert len(heard.messages) >= count + 50, 'the echo did not echo'
        for _ in range(100):  # keep it busy taking messages while the signal arrives
            publisher.publish(String(data=text))
        echo.signal_group(signal.SIGINT)
        for _ in range(200):
            publisher.publish(String(data=text))
        code = echo.process.wait(timeout=10.0)
        assert code == 0, f'attempt {attempt}: exit {code}\n{echo.output()}'
        gone = time.monotonic() + 10.0  # the next attempt waits for a new echo
        while ros_graph.helper.count_subscribers('/input') and time.monotonic() < gone:
            time.sleep(0.05)


def test_stop_escalates_to_kill_for_a_process_that_ignores_signals(node_processes, ros_graph):
    heard = ros_graph.record(String, 'chatter')
    stubborn = node_processes.start(
        'grasp_testing', 'talker', parameters={'ignore_signals': True, 'rate_hz': 50.0}
    )
    heard.wait_for(1, timeout=20.0)
    started = time.monotonic()
    code = stubborn.stop(sigint_timeout=0.5, sigterm_timeout=0.5)
    assert code == -signal.SIGKILL
    assert time.monotonic() - started < 5.0
    assert not _alive(stubborn.pid)


def test_processes_are_stopped_even_when_the_test_fails(pytester):
    """An inner session whose test fails mid-way still leaves nothing running."""
    pytester.makepyfile(
        test_inner='''
        import pathlib

        def test_fails(node_processes):
            p = node_processes.start('grasp_testing', 'talker')
            pathlib.Path(str(pytester_pid_file)).write_text(str(p.pid))
            raise AssertionError('boom')
        '''.replace('pytester_pid_file', repr(str(pytester.path / 'pid')))
    )
    result = pytester.runpytest_subprocess('-p', 'no:cacheprovider')
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(['*output of*talker*'])
    pid = int((pytester.path / 'pid').read_text())
    assert not _alive(pid)
