"""A serialized PolygonStamped: its point count read off its CDR bytes, the bytes written
from numpy, the header's stamp."""

from __future__ import annotations

import struct
from types import SimpleNamespace

import numpy as np
import pytest

from grasp_common.polygon_wire import header_stamp, polygon_point_count, polygon_stamped_bytes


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


@pytest.mark.parametrize('frame_id', ['', 'a', 'ab', 'abc', 'camera_optical_frame'])
def test_the_bytes_from_numpy_are_the_layout_written_out_by_hand(frame_id):
    header = SimpleNamespace(stamp=SimpleNamespace(sec=7, nanosec=5), frame_id=frame_id)
    for points in (0, 3, 64):
        outline = np.column_stack([np.arange(points, dtype=float), np.ones(points)])
        data = polygon_stamped_bytes(outline, header)
        assert data == cdr_polygon(points, frame_id)
        assert polygon_point_count(data) == points and header_stamp(data) == (7, 5)
        with_z = np.column_stack([outline, np.zeros(points)])
        assert polygon_stamped_bytes(with_z, header) == data


@pytest.mark.parametrize('shape', [(5,), (5, 1), (5, 4), (2, 5, 2)])
def test_points_of_another_shape_are_refused(shape):
    with pytest.raises(ValueError, match='expected'):
        polygon_stamped_bytes(np.zeros(shape), SimpleNamespace(
            stamp=SimpleNamespace(sec=0, nanosec=0), frame_id=''))


def test_the_stamp_of_either_byte_order_and_a_short_buffer():
    assert header_stamp(cdr_polygon(0, little=False)) == (7, 5)
    with pytest.raises(ValueError, match='too short'):
        header_stamp(cdr_polygon(0)[:11])
