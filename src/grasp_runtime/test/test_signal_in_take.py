"""A stop signal that arrives while rclpy converts a message it takes (real rclpy, no fakes).

rclpy's C++ calls the message's Python constructor inside ``take_message``, and Python runs a
signal handler at the next bytecode, that is inside the constructor. With a handler that
raises (``KeyboardInterrupt``, what rclpy's own handlers end in) pybind11 reports it as
``RuntimeError: Unable to convert call argument '0' to Python object``: the supervisor exited
1 on one launch shutdown in three. Here the signal is sent from inside the constructor, so
it arrives there every time: with :class:`StopRequest` it is only recorded.
"""

from __future__ import annotations

import os
import signal
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from grasp_runtime import StopRequest, fastest_executor, spin_until_stopped


@pytest.fixture(params=['SingleThreadedExecutor', 'fastest'])
def probe(monkeypatch, request):
    """A node that takes one String from itself; ``arm()`` makes the next String constructed
    (the one rclpy builds in take_message) send SIGINT to this process. On rclpy's
    SingleThreadedExecutor and on the one the workspace's processes spin on."""
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = Node('take_probe', context=context)
    received: list[str] = []
    node.create_subscription(String, 'probe', lambda m: received.append(m.data), 10)
    publisher = node.create_publisher(String, 'probe', 10)
    if request.param == 'fastest':
        executor, _ = fastest_executor(context)
    else:
        executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    armed = {'on': False}
    construct = String.__init__

    def init(self, *args, **kwargs) -> None:
        if armed['on']:
            armed['on'] = False
            os.kill(os.getpid(), signal.SIGINT)
        construct(self, *args, **kwargs)

    monkeypatch.setattr(String, '__init__', init)
    deadline = time.monotonic() + 10.0
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)

    def send() -> None:
        publisher.publish(String(data='hello'))
        armed['on'] = True

    yield executor, send, received, armed
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_a_raising_handler_breaks_take_message(probe):
    """The failure itself (what run_node avoids): KeyboardInterrupt becomes a RuntimeError."""
    executor, send, received, armed = probe
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        send()
        with pytest.raises(RuntimeError, match='Unable to convert'):
            executor.spin_once(timeout_sec=5.0)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert not armed['on'] and received == []


def test_with_a_stop_request_the_signal_is_recorded_and_the_message_delivered(probe):
    executor, send, received, armed = probe
    send()
    with StopRequest() as stop:
        spin_until_stopped(executor, stop)
    assert not armed['on']  # the signal was sent from inside take_message
    assert stop.signal_name == 'SIGINT'
    assert received == ['hello']
