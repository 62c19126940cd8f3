"""polygon_wire against rclpy's own serialization (no DDS needed): the point count read off
rclpy's PolygonStamped, the bytes written from numpy as rclpy reads them, a header's stamp."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point32, PolygonStamped
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Header

from grasp_common.polygon_wire import header_stamp, polygon_point_count, polygon_stamped_bytes


@pytest.mark.parametrize('frame_id', ['', 'x', 'xy', 'xyz', 'camera_optical_frame'])
@pytest.mark.parametrize('points', [0, 1, 3, 100, 2001, 10_000])
def test_the_count_matches_what_rclpy_serialized(frame_id, points):
    message = PolygonStamped()
    message.header.frame_id = frame_id
    message.header.stamp.sec, message.header.stamp.nanosec = 1_700_000_000, 123
    message.polygon.points = [Point32(x=float(i), y=2.0, z=0.0) for i in range(points)]
    assert polygon_point_count(serialize_message(message)) == points


@pytest.mark.parametrize('frame_id', ['', 'x', 'xy', 'xyz', 'camera_optical_frame'])
@pytest.mark.parametrize('points', [0, 1, 3, 84])
def test_the_bytes_written_from_numpy_are_what_rclpy_reads(frame_id, points):
    outline = np.random.default_rng(points).uniform(-700.0, 700.0, (points, 2))
    data = polygon_stamped_bytes(outline, Header(
        stamp=Time(sec=1_700_000_000, nanosec=123), frame_id=frame_id))
    message = deserialize_message(data, PolygonStamped)
    assert message.header.frame_id == frame_id
    assert (message.header.stamp.sec, message.header.stamp.nanosec) == (1_700_000_000, 123)
    read = np.array([(p.x, p.y, p.z) for p in message.polygon.points]).reshape(-1, 3)
    assert np.array_equal(read[:, :2], outline.astype(np.float32)) and not read[:, 2].any()
    assert len(data) == len(serialize_message(message))


@pytest.mark.parametrize('message', [
    CameraInfo(header=Header(stamp=Time(sec=-3, nanosec=999_999_999), frame_id='camera')),
    JointState(header=Header(stamp=Time(sec=1_700_000_000, nanosec=5)), name=['a|b']),
    Image(header=Header(stamp=Time(sec=2, nanosec=1), frame_id='c'), height=1, width=1,
          encoding='mono8', step=1, data=b'\x07'),
])
def test_the_stamp_is_read_off_any_message_that_begins_with_a_header(message):
    stamp = message.header.stamp
    assert header_stamp(serialize_message(message)) == (stamp.sec, stamp.nanosec)
