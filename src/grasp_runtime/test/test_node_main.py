"""run_node: every way a spin can end, with rclpy's process-wide functions replaced.

What matters is the clean-up order and which endings are clean stops; DDS is not needed for
that (each package's tests stop its installed executables with real signals).
"""

from __future__ import annotations

import pytest
from rclpy.executors import ExternalShutdownException

from grasp_runtime import node_main, run_node


class FakeNode:
    def __init__(self, log: list[str]) -> None:
        self.log = log

    def destroy_node(self) -> None:
        self.log.append('destroy')


@pytest.fixture
def fake_rclpy(monkeypatch):
    """rclpy.init/spin/ok/try_shutdown recorded; ``state['spin']`` says how spin ends."""
    log: list[str] = []
    state = {'spin': None, 'ok': False}

    def spin(node):
        log.append('spin')
        if state['spin'] is not None:
            raise state['spin']

    monkeypatch.setattr(node_main.rclpy, 'init', lambda args=None: log.append(f'init {args}'))
    monkeypatch.setattr(node_main.rclpy, 'spin', spin)
    monkeypatch.setattr(node_main.rclpy, 'ok', lambda: state['ok'])
    monkeypatch.setattr(node_main.rclpy, 'try_shutdown', lambda: log.append('shutdown'))
    return log, state


@pytest.mark.parametrize('ending', [None, KeyboardInterrupt(), ExternalShutdownException()])
def test_a_normal_stop_destroys_the_node_then_shuts_down(fake_rclpy, ending):
    log, state = fake_rclpy
    state['spin'] = ending
    run_node(lambda: FakeNode(log), ['prog', '--ros-args'])
    assert log == ["init ['prog', '--ros-args']", 'spin', 'destroy', 'shutdown']


def test_an_rcl_error_of_a_context_already_shut_down_is_a_clean_stop(fake_rclpy):
    # the SIGTERM race: the context is gone (rclpy.ok() is False) when spin raises RCLError
    log, state = fake_rclpy
    state['spin'], state['ok'] = RuntimeError('context is not valid'), False
    run_node(lambda: FakeNode(log))
    assert log[-2:] == ['destroy', 'shutdown']


def test_a_runtime_error_of_a_live_context_is_raised_after_the_clean_up(fake_rclpy):
    log, state = fake_rclpy
    state['spin'], state['ok'] = RuntimeError('a real bug'), True
    with pytest.raises(RuntimeError, match='a real bug'):
        run_node(lambda: FakeNode(log))
    assert log[-2:] == ['destroy', 'shutdown']


def test_a_node_that_cannot_be_made_still_shuts_rclpy_down(fake_rclpy):
    log, _ = fake_rclpy

    def broken():
        raise ValueError('bad parameter')

    with pytest.raises(ValueError, match='bad parameter'):
        run_node(broken)
    assert log == ['init None', 'shutdown']  # no spin, nothing to destroy


@pytest.mark.parametrize(('error', 'context_ok', 'is_stop'), [
    (KeyboardInterrupt(), True, True),
    (ExternalShutdownException(), True, True),
    # pybind11's wrapping of a KeyboardInterrupt raised inside take_message's conversion
    (RuntimeError("Unable to convert call argument '0' to Python object"), False, True),
    (RuntimeError('a real bug'), True, False),
    (ValueError('bad'), False, False),
])
def test_stopped_by_signal_tells_a_stop_from_a_bug(monkeypatch, error, context_ok, is_stop):
    monkeypatch.setattr(node_main.rclpy, 'ok', lambda: context_ok)
    assert node_main.stopped_by_signal(error) is is_stop
