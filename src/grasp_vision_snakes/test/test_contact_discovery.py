"""contact_monitor without objects or pairs measures every pair of the snakes in the graph
(issue 15, B4): the pure parts, and the installed executable against published snakes."""

from __future__ import annotations

import time

from geometry_msgs.msg import Point32, PolygonStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from grasp_vision_snakes.algorithm.contacts import ContactMonitor
from grasp_vision_snakes.contact_monitor_node import ContactMonitorNode
from grasp_vision_snakes.snake_topics import POLYGON_TYPE, snake_objects

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
SQUARE = np.array([[0, 0], [0, 10], [10, 10], [10, 0]], float)


def at(dx: float) -> np.ndarray:
    return SQUARE + np.array([dx, 0.0])


def test_snake_topics_are_the_published_polygons_directly_under_the_namespace():
    topics = [
        ('/snakes/finger1', [POLYGON_TYPE]),
        ('/snakes/block', [POLYGON_TYPE]),
        ('/snakes/finger1/init', [POLYGON_TYPE]),  # one level deeper: the tracker's input
        ('/snakes/status', ['diagnostic_msgs/msg/DiagnosticArray']),
        ('/snakes/debug_image', ['sensor_msgs/msg/Image']),
        ('/snakes/ghost', [POLYGON_TYPE]),  # only a subscriber made it (the supervisor's)
        ('/snakes/a|b', [POLYGON_TYPE]),  # no object name
        ('/left/snakes/bolt', [POLYGON_TYPE]),  # another namespace
        ('/snakesx/bolt', [POLYGON_TYPE]),
        ('/contacts', ['sensor_msgs/msg/JointState']),
    ]
    publishers = {name: 0 if name == '/snakes/ghost' else 1 for name, _ in topics}
    assert snake_objects(topics, '/snakes', publishers.__getitem__) == {
        'block': '/snakes/block', 'finger1': '/snakes/finger1'}
    assert snake_objects(topics, '/left/snakes', publishers.__getitem__) == {
        'bolt': '/left/snakes/bolt'}
    assert snake_objects(topics, '/right/snakes', publishers.__getitem__) == {}


def test_an_every_pair_monitor_grows_and_shrinks_with_its_objects():
    monitor = ContactMonitor.every_pair()
    assert monitor.objects == [] and monitor.pairs == []
    assert monitor.add('a', 1, at(0)) == []  # not added yet: ignored
    assert monitor.add_object('b') == [] and monitor.add_object('a') == [('a', 'b')]
    assert monitor.add_object('a') == []
    monitor.add('a', 2, at(0))
    (frame,) = monitor.add('b', 2, at(14))
    assert [(c.pair, c.distance) for c in frame.contacts] == [('a|b', 4.0)]
    assert monitor.add_object('c') == [('a', 'c'), ('b', 'c')]
    monitor.add('a', 3, at(0))
    monitor.add('b', 3, at(13))
    assert monitor.add('c', 3, at(40))[0].stamp_ns == 3
    # c's tracker goes away: frame 4 no longer waits for it
    monitor.add('a', 4, at(0))
    assert monitor.add('b', 4, at(12)) == []  # c might still send frame 4
    (frame,) = monitor.remove_object('c')
    assert frame.stamp_ns == 4 and [c.pair for c in frame.contacts] == ['a|b']
    assert monitor.objects == ['a', 'b'] and monitor.pairs == [('a', 'b')]
    with pytest.raises(ValueError, match='fixed'):
        ContactMonitor([('a', 'b')]).add_object('c')


def square_message(x0: float, second: int, frame_id: str = 'camera_optical_frame'):
    message = PolygonStamped()
    message.header.stamp.sec = second
    message.header.frame_id = frame_id
    message.polygon.points = [Point32(x=float(x), y=float(y)) for x, y in at(x0)]
    return message


def _publish_until(recorder, publish, count: int, timeout: float = 20.0) -> None:
    """Publish frames (``publish(second)``) until ``count`` contacts came back."""
    deadline = time.monotonic() + timeout
    second = 0
    while len(recorder.messages) < count and time.monotonic() < deadline:
        second += 1
        publish(second)
        time.sleep(0.05)


@pytest.mark.integration
def test_installed_monitor_without_parameters_measures_the_tracked_objects(node_processes,
                                                                           ros_graph):
    finger = ros_graph.publisher(PolygonStamped, 'snakes/finger1', RELIABLE)
    block = ros_graph.publisher(PolygonStamped, 'snakes/block', RELIABLE)
    ros_graph.record(PolygonStamped, 'snakes/ghost')  # a subscriber's topic: no object
    contacts = ros_graph.record(JointState, 'contacts')
    process = node_processes.start('grasp_vision_snakes', 'contact_monitor',
                                   parameters={'discovery_period_s': 0.2})
    process.wait_for_output('discovered /snakes/block, /snakes/finger1', timeout=30.0)
    ros_graph.wait_for_subscribers(finger, timeout=20.0)
    ros_graph.wait_for_subscribers(block, timeout=20.0)
    ros_graph.wait_for_publishers('contacts', timeout=20.0)

    def two(second: int) -> None:
        finger.publish(square_message(0, second))
        block.publish(square_message(13, second))
    _publish_until(contacts, two, 3)
    assert len(contacts.messages) >= 3
    last = contacts.messages[-1]
    assert list(last.name) == ['block|finger1'] and last.position[0] == pytest.approx(3.0)
    assert last.header.frame_id == 'camera_optical_frame'
    out = process.output()
    assert 'no objects or pairs given' in out and 'measuring block|finger1' in out
    assert 'ghost' not in out and 'needs at least one pair' not in out

    # a third object appears: it is subscribed to and measured against the others
    bolt = ros_graph.publisher(PolygonStamped, 'snakes/bolt', RELIABLE)
    process.wait_for_output('discovered /snakes/bolt', timeout=20.0)
    ros_graph.wait_for_subscribers(bolt, timeout=20.0)
    before = len(contacts.messages)

    def three(second: int) -> None:
        two(100 + second)
        bolt.publish(square_message(30, 100 + second))
    _publish_until(contacts, three, before + 3)
    last = contacts.messages[-1]
    assert list(last.name) == ['block|bolt', 'block|finger1', 'bolt|finger1']
    assert list(last.position) == pytest.approx([7.0, 3.0, 20.0])
    # its tracker goes away: no longer measured (and no longer waited for)
    ros_graph.helper.destroy_publisher(bolt)
    process.wait_for_output('/snakes/bolt has no publisher any more', timeout=20.0)
    before = len(contacts.messages)
    _publish_until(contacts, lambda s: two(200 + s), before + 2)
    assert list(contacts.messages[-1].name) == ['block|finger1']
    assert process.running() and 'Traceback' not in process.output()


@pytest.mark.integration
def test_discovery_stays_in_the_monitors_namespace(node_processes, ros_graph):
    left_a = ros_graph.publisher(PolygonStamped, '/left/snakes/a', RELIABLE)
    left_b = ros_graph.publisher(PolygonStamped, '/left/snakes/b', RELIABLE)
    ros_graph.publisher(PolygonStamped, '/snakes/c', RELIABLE)  # the root namespace's
    contacts = ros_graph.record(JointState, '/left/contacts')
    process = node_processes.start('grasp_vision_snakes', 'contact_monitor',
                                   parameters={'discovery_period_s': 0.2},
                                   remappings={'__ns': '/left'})
    process.wait_for_output('discovered /left/snakes/a, /left/snakes/b', timeout=30.0)
    ros_graph.wait_for_subscribers(left_a, timeout=20.0)
    ros_graph.wait_for_subscribers(left_b, timeout=20.0)
    ros_graph.wait_for_publishers('/left/contacts', timeout=20.0)

    def frame(second: int) -> None:
        left_a.publish(square_message(0, second))
        left_b.publish(square_message(11, second))
    _publish_until(contacts, frame, 2)
    assert list(contacts.messages[-1].name) == ['a|b']
    assert '/snakes/c' not in process.output()


def test_with_objects_given_nothing_is_discovered(ros_graph):
    node = ros_graph.add_node(ContactMonitorNode, parameter_overrides=[
        Parameter('objects', value=['finger', 'block'])])
    extra = ros_graph.publisher(PolygonStamped, 'snakes/bolt', RELIABLE)
    time.sleep(0.5)
    assert not node.discovering and extra.get_subscription_count() == 0
    assert sorted(node.subscriptions_by_object) == ['block', 'finger']
    assert node.monitor.pairs == [('finger', 'block')]
