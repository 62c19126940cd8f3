"""The point count of a serialized PolygonStamped, read off its CDR bytes."""

from __future__ import annotations

import struct

import pytest

from grasp_common.polygon_wire import polygon_point_count


def cdr_polygon(points: int, frame_id: str = '', little: bool = True) -> bytes:
    """A PolygonStamped in CDR, written out by hand (the rclpy form is tested in grasp_runtime)."""
    order = '<' if little else '>'
    body = struct.pack(order + 'iI', 7, 5)
    name = frame_id.encode() + b'\0'
    body += struct.pack(order + 'I', len(name)) + name
    body += b'\0' * (-len(body) % 4)
    body += struct.pack(order + 'I', points)
    body += b''.join(struct.pack(order + 'fff', float(i), 1.0, 0.0) for i in range(points))
    return bytes([0, 1 if little else 0, 0, 0]) + body


@pytest.mark.parametrize('frame_id', ['', 'a', 'ab', 'abc', 'camera_optical_frame'])
@pytest.mark.parametrize('little', [True, False])
def test_the_point_count_is_read_off_the_bytes(frame_id, little):
    for points in (0, 3, 64, 10_000):
        assert polygon_point_count(cdr_polygon(points, frame_id, little)) == points


def test_bytes_that_cannot_hold_what_they_claim_are_refused():
    whole = cdr_polygon(10)
    with pytest.raises(ValueError, match='10 points do not fit'):
        polygon_point_count(whole[:-1])
    with pytest.raises(ValueError, match='too short'):
        polygon_point_count(whole[:10])
    huge_name = whole[:12] + struct.pack('<I', 1 << 30) + whole[16:]
    with pytest.raises(ValueError, match='does not fit'):
        polygon_point_count(huge_name)
