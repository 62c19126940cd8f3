"""fastest_executor: rclpy's EventsExecutor, unless a node's callback needs what it cannot pass.

Real rclpy, one private context and node per test, a message sent to itself.
"""

from __future__ import annotations

import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from grasp_runtime import fastest_executor
from grasp_runtime.node_main import EVENTS_EXECUTOR


@pytest.fixture
def node():
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    made = Node('fastest_probe', context=context)
    yield made
    made.destroy_node()
    rclpy.try_shutdown(context=context)


def _deliver(node: Node, executor, received: list) -> None:
    publisher = node.create_publisher(String, 'probe', 10)
    executor.add_node(node)
    deadline = time.monotonic() + 10.0
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    publisher.publish(String(data='hello'))
    while not received and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown(timeout_sec=1.0)


def test_plain_callbacks_spin_on_the_events_executor(node):
    received: list = []
    node.create_subscription(String, 'probe', lambda m: received.append(m.data), 10)
    executor, name = fastest_executor(node.context, [node])
    assert name == EVENTS_EXECUTOR and not isinstance(executor, SingleThreadedExecutor)
    _deliver(node, executor, received)
    assert received == ['hello']


def test_a_callback_taking_message_info_gets_the_single_threaded_executor(node):
    # rclpy 7.1.6's EventsExecutor raises "SystemError: null argument to internal routine"
    # in spin_once for such a callback (the demo's watch, which reads receipt times).
    received: list = []
    node.create_subscription(String, 'probe',
                             lambda m, info: received.append(info['received_timestamp']), 10)
    executor, name = fastest_executor(node.context, [node])
    assert isinstance(executor, SingleThreadedExecutor) and 'MessageInfo' in name
    _deliver(node, executor, received)
    assert len(received) == 1 and received[0] > 0
