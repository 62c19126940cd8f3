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
    assert code in (0, -signal.SIGINT)
    assert not _alive(talker.pid)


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
