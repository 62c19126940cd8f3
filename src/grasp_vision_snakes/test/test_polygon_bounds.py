"""What the vision nodes accept of a polygon (issue 15): oversize polygons are refused before
any geometry (B3), and too small ones are refused with their real point count (B5)."""

from __future__ import annotations

import struct
import time

from builtin_interfaces.msg import Time as TimeMsg
import cv2
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point32, PolygonStamped
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image, JointState

from grasp_vision_snakes.contact_monitor_node import ContactMonitorNode
from grasp_vision_snakes.parameters import object_spec
from grasp_vision_snakes.snake_tracker_node import SnakeTrackerNode

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
WIDTH, HEIGHT = 240, 180


def ring(cx: float, cy: float, r: float, n: int) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


def test_an_oversize_polygon_parameter_is_refused_before_any_geometry():
    for polygon in (ring(100, 90, 20, 2001).ravel().tolist(), ring(100, 90, 20, 2001).tolist()):
        with pytest.raises(ValueError, match=r"'disc': disc.polygon has 2001 points, more than "
                                             r'max_polygon_points 2000'):
            object_spec('disc', polygon)
    assert object_spec('disc', ring(100, 90, 20, 2000).ravel().tolist()).polygon.shape == (2000, 2)
    with pytest.raises(ValueError, match='has 9 points, more than max_polygon_points 8'):
        object_spec('disc', ring(100, 90, 20, 9).ravel().tolist(), max_points=8)


@pytest.mark.parametrize(('polygon', 'count'), [
    ([5.0, 5.0], 'got 1$'),
    ([[5, 5]], 'got 1$'),
    ([5, 5, 9, 9], 'got 2$'),
    ([5, 5, 5, 5, 5, 5], r'got 1 \(3 given, repeats dropped\)$'),
])
def test_a_too_small_init_polygon_states_its_real_count(polygon, count):
    with pytest.raises(ValueError, match="object 'disc': polygon needs at least 3 distinct "
                                         'points, ' + count):
        object_spec('disc', polygon)


def disc_image(cx: float, second: int) -> Image:
    frame = np.full((HEIGHT, WIDTH, 3), 45, np.uint8)
    cv2.circle(frame, (int(cx), 90), 30, (40, 190, 70), -1, cv2.LINE_AA)
    message = Image(height=HEIGHT, width=WIDTH, encoding='rgb8', step=WIDTH * 3)
    message.header.stamp = TimeMsg(sec=second, nanosec=0)
    message.data = frame.tobytes()
    return message


@pytest.fixture
def tracker(ros_graph):
    node = ros_graph.add_node(SnakeTrackerNode, parameter_overrides=[
        Parameter('objects', value=['disc']),
        Parameter('disc.polygon', value=ring(100, 90, 20, 24).ravel().tolist()),
        Parameter('disc.appearance', value='hsv_box')])
    images = ros_graph.publisher(Image, 'camera/image_raw', RELIABLE)
    ros_graph.wait_for_subscribers(images)
    return node, images


def test_the_tracker_refuses_oversize_and_one_point_polygon_parameters(ros_graph, tracker):
    node, _ = tracker

    def set_polygon(points) -> tuple[bool, str]:
        request = SetParameters.Request(parameters=[
            Parameter('disc.polygon', value=points).to_parameter_msg()])
        result = ros_graph.call(SetParameters, 'snake_tracker/set_parameters', request).results[0]
        return result.successful, result.reason

    ok, reason = set_polygon(ring(100, 90, 20, 5000).ravel().tolist())
    assert not ok and 'disc.polygon has 5000 points, more than max_polygon_points 2000' in reason
    ok, reason = set_polygon([5.0, 5.0])
    assert not ok and 'polygon needs at least 3 distinct points, got 1' in reason
    assert node.set_parameters([Parameter('max_polygon_points', value=8000)])[0].successful
    assert set_polygon(ring(100, 90, 20, 5000).ravel().tolist())[0]  # the limit is the node's


def test_oversize_init_polygons_are_dropped_counted_and_a_good_one_still_works(ros_graph,
                                                                              tracker):
    _, images = tracker
    snakes = ros_graph.record(PolygonStamped, 'snakes/disc')
    status = ros_graph.record(DiagnosticArray, 'snakes/status')
    init = ros_graph.publisher(PolygonStamped, 'snakes/disc/init',
                               QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
    ros_graph.wait_for_subscribers(init)
    images.publish(disc_image(100, 1))
    snakes.wait_for(1, timeout=10.0)
    flood = PolygonStamped()
    flood.polygon.points = [Point32(x=float(x), y=float(y)) for x, y in ring(170, 90, 22, 10_000)]
    data = serialize_message(flood)
    for _ in range(20):
        init.publish(data)
    hand = PolygonStamped()
    hand.polygon.points = [Point32(x=float(x), y=float(y)) for x, y in ring(170, 90, 22, 24)]
    init.publish(hand)
    time.sleep(0.5)
    images.publish(disc_image(170, 2))  # far beyond any window: only the hand polygon finds it
    snakes.wait_for(2, timeout=10.0)
    points = np.array([(p.x, p.y) for p in snakes.messages[-1].polygon.points])
    assert np.abs(np.hypot(points[:, 0] - 170, points[:, 1] - 90) - 30).mean() < 1.0
    report = status.wait_for(2, timeout=10.0)[-1]
    node_status = next(s for s in report.status if s.hardware_id == 'snake_tracker')
    assert {v.key: v.value for v in node_status.values}['oversize_polygons_dropped'] == '20'


def _restamped(data: bytearray, second: int) -> bytes:
    struct.pack_into('<iI', data, 4, second, 0)  # little-endian CDR: the stamp after 4 bytes
    return bytes(data)


def square(x0: float, second: int) -> PolygonStamped:
    message = PolygonStamped()
    message.header.stamp.sec = second
    message.polygon.points = [Point32(x=float(x), y=float(y)) for x, y in
                              [(x0, 0), (x0, 10), (x0 + 10, 10), (x0 + 10, 0)]]
    return message


@pytest.mark.integration
def test_the_contact_monitor_drops_a_flood_and_measures_every_frame(node_processes, ros_graph):
    finger = ros_graph.publisher(PolygonStamped, 'snakes/finger', RELIABLE)
    block = ros_graph.publisher(PolygonStamped, 'snakes/block', RELIABLE)
    contacts = ros_graph.record(JointState, 'contacts')
    process = node_processes.start('grasp_vision_snakes', 'contact_monitor',
                                   parameters={'objects': ['finger', 'block']})
    ros_graph.wait_for_subscribers(finger, timeout=30.0)
    ros_graph.wait_for_subscribers(block, timeout=30.0)
    ros_graph.wait_for_publishers('contacts', timeout=30.0)
    flood = PolygonStamped()
    flood.polygon.points = [Point32(x=float(x), y=float(y)) for x, y in ring(5, 5, 4, 10_000)]
    template = bytearray(serialize_message(flood))
    assert template[1] == 1
    # Frames without a flood until the first contacts come back: discovery may match the
    # monitor's /contacts with this recorder a little after the graph lists the publisher,
    # and what is published before that is not this test's subject.
    first = 1
    while not contacts.messages and first < 300:
        finger.publish(square(0, first))
        block.publish(square(10 + first % 5, first))
        first += 1
        time.sleep(1 / 30)
    assert contacts.messages, 'no /contacts from the monitor within 10 s of frames'
    started = time.monotonic()
    frames = 60
    last = first + frames - 1
    for second in range(first, last + 1):  # ten oversize polygons after each frame's finger
        finger.publish(square(0, second))
        data = _restamped(template, second)
        for _ in range(10):
            finger.publish(data)
        block.publish(square(10 + second % 5, second))
        time.sleep(1 / 30)
    flood_s = time.monotonic() - started
    contacts.wait_for(1, timeout=10.0, predicate=lambda m: m.header.stamp.sec == last)
    measured = {m.header.stamp.sec: m.position[0] for m in contacts.messages
                if m.header.stamp.sec >= first}
    assert len(measured) >= 0.9 * frames  # one contacts message a frame
    assert all(measured[s] == pytest.approx(s % 5) for s in measured)  # from the real squares
    out = process.output()
    warnings = out.count('dropping oversize polygons on /snakes/finger')
    assert 1 <= warnings <= 1 + int(flood_s / 5.0), (warnings, flood_s)
    assert '10000 points, more than max_polygon_points 2000' in out
    assert process.running() and 'Traceback' not in out


def test_the_contact_monitor_counts_what_it_dropped(ros_graph):
    node = ros_graph.add_node(ContactMonitorNode, parameter_overrides=[
        Parameter('objects', value=['finger', 'block']), Parameter('max_polygon_points', value=4)])
    finger = ros_graph.publisher(PolygonStamped, 'snakes/finger', RELIABLE)
    block = ros_graph.publisher(PolygonStamped, 'snakes/block', RELIABLE)
    ros_graph.wait_for_subscribers(finger)
    ros_graph.wait_for_subscribers(block)
    contacts = ros_graph.record(JointState, 'contacts')
    five = square(0, 1)
    five.polygon.points.append(Point32(x=5.0, y=-3.0))
    finger.publish(five)  # 5 points: over the limit of 4
    finger.publish(square(0, 1))
    block.publish(square(12, 1))
    assert contacts.wait_for(1, timeout=10.0)[0].position[0] == pytest.approx(2.0)
    assert node.oversize_dropped == 1


@pytest.mark.integration
def test_the_installed_tracker_says_how_many_points_its_polygon_had(node_processes):
    process = node_processes.start('grasp_vision_snakes', 'snake_tracker',
                                   parameters={'objects': ['disc'], 'disc.polygon': [5.0, 5.0]})
    out = process.wait_for_output('not tracking', timeout=30.0)
    assert ("not tracking: object 'disc': polygon needs at least 3 distinct points, got 1"
            in out), out
    assert process.running()
