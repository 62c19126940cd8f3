"""run_node: how a node process stops, with rclpy's process-wide functions replaced.

What matters is that rclpy gets no signal handlers, that a stop signal ends the spin between
two callbacks and a second one changes nothing, and the clean-up order (node destroyed while
the context is valid, then the context shut down); DDS is not needed for that. Each package's
tests stop its installed executables with real signals.
"""

from __future__ import annotations

import os
import signal

import pytest
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from grasp_runtime import node_main, run_node
from grasp_runtime.priority import PriorityResult


class FakeNode:
    def __init__(self, log: list[str], on_destroy=None) -> None:
        self.log = log
        self.on_destroy = on_destroy

    def destroy_node(self) -> None:
        if self.on_destroy is not None:
            self.on_destroy()
        self.log.append('destroy')

    def has_parameter(self, name: str) -> bool:
        return False


@pytest.fixture
def signals_back():
    """The test's process gets its SIGINT and SIGTERM handlers back, whatever run_node did."""
    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    yield
    for sig, handler in before.items():
        signal.signal(sig, handler)


@pytest.fixture
def fake_rclpy(monkeypatch, signals_back):
    """rclpy.init/try_shutdown and the executor recorded; ``state['spin']`` is called on each
    spin_once (it may raise, send a signal, or shut the context down)."""
    log: list[str] = []
    state = {'spin': None, 'ok': True, 'spins': 0}

    class FakeContext:
        def ok(self) -> bool:
            return state['ok']

    class FakeExecutor:
        context = FakeContext()

        def add_node(self, node) -> None:
            log.append('add')

        def spin_once(self, timeout_sec=None) -> None:
            assert timeout_sec is not None and 0 < timeout_sec <= 0.5  # stops are looked at
            state['spins'] += 1
            if state['spin'] is not None:
                state['spin']()

        def shutdown(self, timeout_sec=None) -> None:
            log.append('executor shutdown')

    def init(args=None, signal_handler_options=None) -> None:
        log.append(f'init {args} {signal_handler_options}')

    def setting(name: str):
        return lambda: state['settings'].append((name, len(log)))

    # the process-wide settings, recorded with how much of the log came before them
    state['settings'] = []
    monkeypatch.setattr(node_main, 'keep_freed_memory', setting('allocator'))
    monkeypatch.setattr(node_main, 'limit_opencv_threads', setting('opencv threads'))
    monkeypatch.setattr(node_main.rclpy, 'init', init)
    monkeypatch.setattr(node_main.rclpy, 'try_shutdown', lambda: log.append('shutdown'))
    monkeypatch.setattr(node_main, 'fastest_executor',
                        lambda context=None, nodes=(): (FakeExecutor(), node_main.EVENTS_EXECUTOR))
    return log, state


def _after(count: int, action):
    calls = {'n': 0}

    def spin() -> None:
        calls['n'] += 1
        if calls['n'] == count:
            action()
    return spin


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_the_spin_and_a_second_one_during_the_clean_up_changes_nothing(
        fake_rclpy, sig):
    log, state = fake_rclpy
    state['spin'] = _after(3, lambda: os.kill(os.getpid(), sig))
    # a second signal while the node is destroyed: with rclpy's handlers a KeyboardInterrupt
    run_node(lambda: FakeNode(log, on_destroy=lambda: os.kill(os.getpid(), signal.SIGINT)),
             ['prog', '--ros-args'])
    assert log == [f"init ['prog', '--ros-args'] {SignalHandlerOptions.NO}", 'add',
                   'executor shutdown', 'destroy', 'shutdown']
    assert state['spins'] == 3
    # stopping for good: further signals are ignored until the process has exited
    assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_IGN
    os.kill(os.getpid(), signal.SIGINT)


def test_a_context_shut_down_elsewhere_ends_the_spin_cleanly(fake_rclpy):
    log, state = fake_rclpy

    def shut_down() -> None:
        state['ok'] = False
    state['spin'] = _after(2, shut_down)
    run_node(lambda: FakeNode(log))
    assert log[-3:] == ['executor shutdown', 'destroy', 'shutdown']
    assert state['spins'] == 2


def test_an_external_shutdown_exception_is_a_clean_stop(fake_rclpy):
    log, state = fake_rclpy

    def shut_down() -> None:
        raise ExternalShutdownException()
    state['spin'] = shut_down
    run_node(lambda: FakeNode(log))
    assert log[-3:] == ['executor shutdown', 'destroy', 'shutdown']


def test_a_real_error_is_raised_after_the_clean_up_and_the_handlers_are_restored(fake_rclpy):
    log, state = fake_rclpy
    before = signal.getsignal(signal.SIGINT)

    def bug() -> None:
        raise RuntimeError('a real bug')
    state['spin'] = bug
    with pytest.raises(RuntimeError, match='a real bug'):
        run_node(lambda: FakeNode(log))
    assert log[-3:] == ['executor shutdown', 'destroy', 'shutdown']
    assert signal.getsignal(signal.SIGINT) is before  # no stop was asked for


def test_a_node_that_cannot_be_made_still_shuts_rclpy_down(fake_rclpy):
    log, _ = fake_rclpy

    def broken():
        raise ValueError('bad parameter')

    with pytest.raises(ValueError, match='bad parameter'):
        run_node(broken)
    assert log == [f'init None {SignalHandlerOptions.NO}', 'shutdown']  # nothing to destroy


class FakeLogger:
    def __init__(self, log: list[str]) -> None:
        self.log = log

    def info(self, text: str) -> None:
        self.log.append(f'info {text}')

    def warning(self, text: str) -> None:
        self.log.append(f'warning {text}')


class FakeParameterNode(FakeNode):
    """A node that declares ``niceness`` and ``realtime_priority``."""

    def __init__(self, log: list[str], niceness: int, priority: int, name: str) -> None:
        super().__init__(log, on_destroy=lambda: log.append(f'destroy {name}'))
        self.values = {'niceness': niceness, 'realtime_priority': priority}

    def has_parameter(self, name: str) -> bool:
        return name in self.values

    def get_parameter(self, name: str):
        return type('Parameter', (), {'value': self.values[name]})()

    def get_logger(self) -> FakeLogger:
        return FakeLogger(self.log)


def test_several_nodes_spin_on_one_executor_and_are_destroyed_in_the_order_given(
        fake_rclpy, monkeypatch):
    log, state = fake_rclpy
    asked: list[tuple[str, int]] = []
    monkeypatch.setattr(node_main, 'request_niceness', lambda value: asked.append(
        ('niceness', value)) or PriorityResult(value, True, 3, f'niceness {value} here'))
    monkeypatch.setattr(node_main, 'request_realtime', lambda value: asked.append(
        ('fifo', value)) or PriorityResult(value, False, 0, 'refused here'))
    state['spin'] = _after(2, lambda: os.kill(os.getpid(), signal.SIGINT))
    node_main.run_nodes(lambda: [FakeParameterNode(log, -5, 0, 'first'),
                                 FakeParameterNode(log, -10, 30, 'second')], ['prog'])
    # the process asks once for each: the lowest niceness, the highest real-time priority
    assert asked == [('niceness', -10), ('fifo', 30)]
    assert 'info niceness -10 here' in log and 'warning refused here' in log  # said once
    assert log.count('add') == 2
    assert log[-6:] == ['executor shutdown', 'destroy first', 'destroy', 'destroy second',
                        'destroy', 'shutdown']


def test_real_time_not_asked_for_is_not_mentioned(fake_rclpy, monkeypatch):
    log, state = fake_rclpy
    monkeypatch.setattr(node_main, 'request_niceness', lambda value: PriorityResult(
        value, True, 1, 'nice'))
    state['spin'] = _after(1, lambda: os.kill(os.getpid(), signal.SIGINT))
    node_main.run_nodes(lambda: [FakeParameterNode(log, -10, 0, 'only')], ['prog'])
    assert 'info nice' in log and not any('realtime' in line for line in log)


def test_a_process_of_nodes_without_the_parameter_asks_for_nothing(fake_rclpy, monkeypatch):
    log, state = fake_rclpy
    monkeypatch.setattr(node_main, 'request_realtime', lambda priority: pytest.fail(
        'asked for real-time'))
    monkeypatch.setattr(node_main, 'request_niceness', lambda value: pytest.fail(
        'asked for a niceness'))
    state['spin'] = _after(1, lambda: os.kill(os.getpid(), signal.SIGINT))
    run_node(lambda: FakeNode(log), ['prog'])
    assert 'destroy' in log


def test_the_allocator_and_opencv_are_set_before_rclpy_starts(fake_rclpy):
    log, state = fake_rclpy
    state['spin'] = lambda: os.kill(os.getpid(), signal.SIGINT)
    run_node(lambda: FakeNode(log))
    assert state['settings'] == [('allocator', 0), ('opencv threads', 0)]
    assert log[0].startswith('init')
