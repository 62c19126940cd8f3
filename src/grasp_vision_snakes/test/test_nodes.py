"""The snake_tracker and contact_monitor nodes, in-process and as installed executables."""

from __future__ import annotations

import time

from builtin_interfaces.msg import Time as TimeMsg
import cv2
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Point32, PolygonStamped
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CompressedImage, Image, JointState
from std_srvs.srv import Trigger

from grasp_vision_snakes.contact_monitor_node import ContactMonitorNode
from grasp_vision_snakes.snake_tracker_node import SnakeTrackerNode

WIDTH, HEIGHT = 240, 180
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def disc_frame(cx: float, cy: float = 90.0, radius: int = 30) -> np.ndarray:
    frame = np.full((HEIGHT, WIDTH, 3), 45, np.uint8)
    cv2.circle(frame, (int(cx * 16), int(cy * 16)), radius * 16, (40, 190, 70), -1,
               cv2.LINE_AA, shift=4)
    return frame


def circle(cx: float, cy: float, r: float, n: int = 24) -> list[float]:
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)]).ravel().tolist()


def image_message(frame: np.ndarray, stamp_sec: int, encoding: str = 'rgb8') -> Image:
    if encoding == 'bgr8':
        data = cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)
    elif encoding == 'mono8':
        data = cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY)
    else:
        data = frame
    channels = 1 if data.ndim == 2 else 3
    message = Image(height=HEIGHT, width=WIDTH, encoding=encoding, step=WIDTH * channels)
    message.header.stamp = TimeMsg(sec=stamp_sec, nanosec=0)
    message.header.frame_id = 'camera_optical_frame'
    message.data = data.tobytes()
    return message


def tracker_parameters(**extra) -> list[Parameter]:
    values = {'objects': ['disc'], 'disc.polygon': circle(100, 90, 20),
              'disc.appearance': 'hsv_box',
              **extra}
    return [Parameter(name, value=value) for name, value in values.items()]


def boundary_error(polygon: PolygonStamped, cx: float, cy: float = 90.0, r: float = 30.0):
    points = np.array([(p.x, p.y) for p in polygon.polygon.points])
    return float(np.abs(np.hypot(points[:, 0] - cx, points[:, 1] - cy) - r).mean())


@pytest.fixture
def tracker(ros_graph):
    node = ros_graph.add_node(SnakeTrackerNode, parameter_overrides=tracker_parameters())
    images = ros_graph.publisher(Image, 'camera/image_raw', RELIABLE)
    ros_graph.wait_for_subscribers(images)
    return node, images


def test_tracks_and_copies_the_image_header(ros_graph, tracker):
    _, images = tracker
    snakes = ros_graph.record(PolygonStamped, 'snakes/disc')
    status = ros_graph.record(DiagnosticArray, 'snakes/status')
    for second in range(1, 6):
        images.publish(image_message(disc_frame(100 + 2 * second), second))
        snakes.wait_for(second, timeout=10.0)
    last = snakes.messages[-1]
    assert [m.header.stamp.sec for m in snakes.messages] == [1, 2, 3, 4, 5]
    assert last.header.frame_id == 'camera_optical_frame'
    assert boundary_error(last, cx=110) < 1.0
    assert all(p.z == 0.0 for p in last.polygon.points)
    report = status.wait_for(5, timeout=10.0)[-1]
    disc = next(s for s in report.status if s.hardware_id == 'disc')
    assert disc.name == 'snake_tracker/disc'
    assert disc.level == DiagnosticStatus.OK
    assert {v.key for v in disc.values} >= {'iterations', 'points_moved', 'area', 'energy'}
    assert report.header.stamp.sec == 5
    node_status = next(s for s in report.status if s.hardware_id == 'snake_tracker')
    values = {v.key: v.value for v in node_status.values}
    assert values['frames'] == '5'
    assert float(values['process_ms_median']) > 0
    # stamps of 1970 (sec 1 … 5): decades old on arrival, and said so
    assert float(values['image_age_ms_median']) > 1e12


@pytest.mark.parametrize('encoding', ['bgr8', 'mono8'])
def test_accepts_other_encodings(ros_graph, encoding):
    # mono8: the colour is gone, so give a grey range that matches the disc's brightness.
    grey = cv2.cvtColor(np.uint8([[[40, 190, 70]]]), cv2.COLOR_RGB2GRAY)[0, 0]
    extra = {'disc.color_range': [0, 0, int(grey) - 30, 179, 40, int(grey) + 30]} \
        if encoding == 'mono8' else {}
    ros_graph.add_node(SnakeTrackerNode, parameter_overrides=tracker_parameters(**extra))
    images = ros_graph.publisher(Image, 'camera/image_raw', RELIABLE)
    ros_graph.wait_for_subscribers(images)
    snakes = ros_graph.record(PolygonStamped, 'snakes/disc')
    for second in range(1, 4):
        images.publish(image_message(disc_frame(100), second, encoding))
        snakes.wait_for(second, timeout=10.0)
    assert boundary_error(snakes.messages[-1], cx=100) < 1.0


def test_compressed_transport(ros_graph):
    ros_graph.add_node(SnakeTrackerNode,
                       parameter_overrides=tracker_parameters(image_transport='compressed'))
    images = ros_graph.publisher(CompressedImage, 'camera/image_raw/compressed', RELIABLE)
    ros_graph.wait_for_subscribers(images)
    snakes = ros_graph.record(PolygonStamped, 'snakes/disc')
    ok, png = cv2.imencode('.png', cv2.cvtColor(disc_frame(100), cv2.COLOR_RGB2BGR))
    assert ok
    for second in range(1, 4):
        message = CompressedImage(format='png', data=png.tobytes())
        message.header.stamp.sec = second
        images.publish(message)
        snakes.wait_for(second, timeout=10.0)
    assert boundary_error(snakes.messages[-1], cx=100) < 1.0


def test_a_bad_image_is_skipped_not_fatal(ros_graph, tracker):
    node, images = tracker
    snakes = ros_graph.record(PolygonStamped, 'snakes/disc')
    wrong = image_message(disc_frame(100), 1)
    wrong.encoding = '32FC1'
    short = image_message(disc_frame(100), 2)
    short.data = short.data[:100]
    # One at a time: the tracker keeps only the newest two frames (depth 2).
    for count, bad in enumerate((wrong, short), start=1):
        images.publish(bad)
        deadline = time.monotonic() + 10.0
        while node.decode_errors < count and time.monotonic() < deadline:
            time.sleep(0.01)
        assert node.decode_errors == count
    images.publish(image_message(disc_frame(100), 3))
    assert snakes.wait_for(1, timeout=10.0)[0].header.stamp.sec == 3
    assert node.decode_errors == 2


def test_init_topic_moves_the_snake_and_bad_polygons_are_refused(ros_graph, tracker):
    _, images = tracker
    snakes = ros_graph.record(PolygonStamped, 'snakes/disc')
    init = ros_graph.publisher(PolygonStamped, 'snakes/disc/init', RELIABLE)
    ros_graph.wait_for_subscribers(init)
    images.publish(image_message(disc_frame(100), 1))
    snakes.wait_for(1, timeout=10.0)
    bad = PolygonStamped()
    bad.polygon.points = [Point32(x=1.0, y=1.0), Point32(x=float('nan'), y=2.0)]
    init.publish(bad)
    # The disc jumps far away (beyond any window); a hand-given polygon brings the snake.
    hand = PolygonStamped()
    hand.polygon.points = [Point32(x=float(x), y=float(y)) for x, y in
                           np.array(circle(170, 90, 22)).reshape(-1, 2)[::-1]]
    init.publish(hand)
    time.sleep(0.3)
    images.publish(image_message(disc_frame(170), 2))
    snakes.wait_for(2, timeout=10.0)
    assert boundary_error(snakes.messages[-1], cx=170) < 1.0


def test_reinitialize_service_finds_the_object_by_colour(ros_graph, tracker):
    _, images = tracker
    snakes = ros_graph.record(PolygonStamped, 'snakes/disc')
    images.publish(image_message(disc_frame(100), 1))
    snakes.wait_for(1, timeout=10.0)
    response = ros_graph.call(Trigger, 'snakes/reinitialize', Trigger.Request())
    assert response.success, response.message
    images.publish(image_message(disc_frame(180, 110), 2))
    snakes.wait_for(2, timeout=10.0)
    assert boundary_error(snakes.messages[-1], cx=180, cy=110) < 1.0


def test_weights_change_at_run_time_and_bad_values_are_refused(ros_graph, tracker):
    node, _ = tracker
    request = SetParameters.Request(parameters=[
        Parameter('gamma', value=2.0).to_parameter_msg(),
        Parameter('window', value=4).to_parameter_msg(),
        Parameter('alpha', value='strong').to_parameter_msg(),
    ])
    results = ros_graph.call(SetParameters, 'snake_tracker/set_parameters', request).results
    assert results[0].successful
    assert not results[1].successful and 'odd' in results[1].reason
    assert not results[2].successful
    assert node.pipeline.tracker.params.greedy.gamma == 2.0
    assert node.pipeline.tracker.params.greedy.window == 5


def test_the_fit_kernel_is_warmed_up_at_start_and_when_it_changes(ros_graph, monkeypatch):
    from grasp_vision_snakes import snake_tracker_node

    asked = []
    real_warm_up = snake_tracker_node.warm_up

    def recording(kernel):
        asked.append(kernel)
        return real_warm_up(kernel)

    monkeypatch.setattr(snake_tracker_node, 'warm_up', recording)
    node = ros_graph.add_node(SnakeTrackerNode, parameter_overrides=tracker_parameters())
    assert asked == ['auto'] and node.frames == 0  # before the first frame
    request = SetParameters.Request(parameters=[
        Parameter('kernel', value='numpy').to_parameter_msg(),
        Parameter('kernel', value='gpu').to_parameter_msg(),
    ])
    results = ros_graph.call(SetParameters, 'snake_tracker/set_parameters', request).results
    assert results[0].successful
    assert not results[1].successful and 'kernel must be one of' in results[1].reason
    assert asked == ['auto', 'numpy']
    assert node.pipeline.tracker.params.greedy.kernel == 'numpy'


def test_the_object_model_changes_at_run_time_and_a_bad_one_is_refused(ros_graph, tracker):
    node, _ = tracker
    assert node.pipeline.tracker.appearance_of('disc') == 'hsv_box'
    request = SetParameters.Request(parameters=[
        Parameter('disc.appearance', value='histogram').to_parameter_msg(),
        Parameter('disc.appearance', value='magic').to_parameter_msg(),
    ])
    results = ros_graph.call(SetParameters, 'snake_tracker/set_parameters', request).results
    assert results[0].successful
    assert not results[1].successful and 'appearance must be one of' in results[1].reason
    assert node.pipeline.tracker.appearance_of('disc') == 'histogram'


def test_misconfigured_tracker_stays_up_and_says_why(ros_graph):
    ros_graph.add_node(SnakeTrackerNode, parameter_overrides=[
        Parameter('objects', value=['ghost'])])
    images = ros_graph.publisher(Image, 'camera/image_raw', RELIABLE)
    ros_graph.wait_for_subscribers(images)
    status = ros_graph.record(DiagnosticArray, 'snakes/status')
    images.publish(image_message(disc_frame(100), 1))
    report = status.wait_for(1, timeout=10.0)[0]
    assert report.status[0].level == DiagnosticStatus.ERROR
    assert 'ghost' in report.status[0].message


def test_debug_image_is_published_while_subscribed(ros_graph, tracker):
    _, images = tracker
    debug = ros_graph.record(Image, 'snakes/debug_image')
    snakes = ros_graph.record(PolygonStamped, 'snakes/disc')
    time.sleep(0.5)  # discovery of the debug subscriber
    images.publish(image_message(disc_frame(100), 7))
    snakes.wait_for(1, timeout=10.0)
    frame = debug.wait_for(1, timeout=10.0)[0]
    assert (frame.width, frame.height, frame.encoding) == (WIDTH, HEIGHT, 'rgb8')
    assert frame.header.stamp.sec == 7


def square(x0: float, y0: float, size: float) -> PolygonStamped:
    polygon = PolygonStamped()
    polygon.polygon.points = [Point32(x=float(x), y=float(y)) for x, y in
                              [(x0, y0), (x0, y0 + size), (x0 + size, y0 + size), (x0 + size, y0)]]
    return polygon


def test_contact_monitor_pairs_by_stamp(ros_graph):
    ros_graph.add_node(ContactMonitorNode, parameter_overrides=[
        Parameter('objects', value=['finger', 'block'])])
    finger = ros_graph.publisher(PolygonStamped, 'snakes/finger', RELIABLE)
    block = ros_graph.publisher(PolygonStamped, 'snakes/block', RELIABLE)
    ros_graph.wait_for_subscribers(finger)
    ros_graph.wait_for_subscribers(block)
    contacts = ros_graph.record(JointState, 'contacts')
    for second, gap in ((1, 10.0), (2, 4.0), (3, 0.0)):
        f = square(0, 0, 10)
        b = square(10 + gap, 0, 10)
        for polygon in (f, b):
            polygon.header.stamp.sec = second
            polygon.header.frame_id = 'camera_optical_frame'
        finger.publish(f)
        block.publish(b)
        contacts.wait_for(second, timeout=10.0)
    frames = contacts.messages
    assert [m.name for m in frames] == [['finger|block']] * 3
    assert [m.position[0] for m in frames] == pytest.approx([10.0, 4.0, 0.0])
    assert frames[1].velocity[0] == pytest.approx(-6.0)  # px/s, closing
    assert [m.header.stamp.sec for m in frames] == [1, 2, 3]
    assert frames[0].header.frame_id == 'camera_optical_frame'


def two_discs_frame(left: float, right: float) -> np.ndarray:
    frame = np.full((HEIGHT, WIDTH, 3), 45, np.uint8)
    cv2.circle(frame, (int(left), 90), 25, (40, 190, 70), -1)  # green
    cv2.circle(frame, (int(right), 90), 25, (200, 40, 40), -1)  # red
    return frame


def test_the_tracker_publishes_the_contacts_itself_and_hands_each_frame_over(ros_graph):
    """publish_contacts: /contacts from the tracker, stamped like the image, the distances
    of its own polygons; a frame listener gets the same messages by a call."""
    node = ros_graph.add_node(SnakeTrackerNode, parameter_overrides=[
        Parameter('objects', value=['left', 'right']),
        Parameter('left.polygon', value=circle(60, 90, 20)),
        Parameter('left.color_range', value=[50, 100, 80, 80, 255, 255]),
        Parameter('right.polygon', value=circle(150, 90, 20)),
        Parameter('right.color_range', value=[170, 100, 80, 10, 255, 255]),
        Parameter('publish_contacts', value=True)])
    handed = []
    made_before = []  # whether the polygon messages existed when the listener was called

    def listener(frame) -> None:
        made_before.append(any(kind in frame.__dict__
                               for kind in ('polygons', 'serialized_polygons')))
        handed.append(frame)

    node.add_frame_listener(listener)
    contacts = ros_graph.record(JointState, 'contacts')
    images = ros_graph.publisher(Image, 'camera/image_raw', RELIABLE)
    ros_graph.wait_for_subscribers(images)
    for second in range(1, 4):
        images.publish(image_message(two_discs_frame(60, 150), second))
        contacts.wait_for(second, timeout=10.0)
    last = contacts.messages[-1]
    assert last.header.stamp.sec == 3 and list(last.name) == ['left|right']
    assert last.position[0] == pytest.approx(150 - 60 - 50, abs=2.0)  # the gap, px
    assert len(handed) == 3 and handed[-1].contacts.position[0] == last.position[0]
    assert set(handed[-1].outlines) == {'left', 'right'}
    assert made_before == [False] * 3  # the listener acts before any message is made
    points = [(p.x, p.y) for p in handed[-1].polygons['left'].polygon.points]
    assert np.allclose(points, handed[-1].outlines['left'], atol=1e-4)
    assert handed[-1].status.header.stamp.sec == 3
    values = {v.key: v.value for v in handed[-1].status.status[-1].values}
    assert float(values['process_ms']) > 0 and 'image_age_ms' in values


def test_without_publish_contacts_the_tracker_leaves_contacts_to_the_monitor(ros_graph,
                                                                               tracker):
    node, _ = tracker
    assert node.contacts_publisher is None
    assert node.count_publishers('contacts') == 0


def test_contacts_of_unknown_pairs_are_refused_and_tracking_goes_on(ros_graph):
    node = ros_graph.add_node(SnakeTrackerNode, parameter_overrides=tracker_parameters(
        publish_contacts=True, pairs=['disc|ghost']))
    assert node.pipeline is not None and node.pipeline.contact_monitor is None


def test_installed_tracker_with_a_params_file(node_processes, ros_graph, tmp_path):
    params = tmp_path / 'tracker.yaml'
    params.write_text(
        'snake_tracker:\n  ros__parameters:\n    objects: [disc]\n'
        f'    disc:\n      polygon: {circle(100, 90, 20)}\n    gamma: 1.2\n'
    )
    images = ros_graph.publisher(Image, 'camera/image_raw', RELIABLE)
    snakes = ros_graph.record(PolygonStamped, 'snakes/disc')
    process = node_processes.start('grasp_vision_snakes', 'snake_tracker', params_files=[params])
    ros_graph.wait_for_subscribers(images, timeout=30.0)
    ros_graph.wait_for_publishers('snakes/disc', timeout=30.0)
    # A camera streams: the best-effort subscription may miss the first frames after
    # discovery, so keep sending until three have been tracked.
    deadline = time.monotonic() + 20.0
    second = 0
    while len(snakes.messages) < 3 and time.monotonic() < deadline:
        second += 1
        images.publish(image_message(disc_frame(100), second))
        time.sleep(0.1)
    assert len(snakes.messages) >= 3
    assert boundary_error(snakes.messages[-1], cx=100) < 1.0
    assert process.running()
    assert process.stop() in (0, -2)
