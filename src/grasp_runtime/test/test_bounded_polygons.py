"""The point count read off rclpy's own serialization of PolygonStamped (no DDS needed)."""

from __future__ import annotations

from geometry_msgs.msg import Point32, PolygonStamped
import pytest
from rclpy.serialization import serialize_message

from grasp_common.polygon_wire import polygon_point_count


@pytest.mark.parametrize('frame_id', ['', 'x', 'xy', 'xyz', 'camera_optical_frame'])
@pytest.mark.parametrize('points', [0, 1, 3, 100, 2001, 10_000])
def test_the_count_matches_what_rclpy_serialized(frame_id, points):
    message = PolygonStamped()
    message.header.frame_id = frame_id
    message.header.stamp.sec, message.header.stamp.nanosec = 1_700_000_000, 123
    message.polygon.points = [Point32(x=float(i), y=2.0, z=0.0) for i in range(points)]
    assert polygon_point_count(serialize_message(message)) == points
