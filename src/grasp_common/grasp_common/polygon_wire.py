"""The point count of a serialized ``geometry_msgs/PolygonStamped``, read off its CDR bytes.

A node can then refuse an oversize polygon before rclpy turns it into Python objects: with
the PyPI rclpy here, deserializing a 10 000-point polygon takes about 20 ms (a snake of a
hundred points, 0.2 ms), so a flood of them would stall a node even if it dropped each one
in its callback. Reading the count costs a few microseconds, whatever the size. No ROS here.

The layout (XCDR1 and XCDR2 alike: the type is final and nothing in it is wider than 4
bytes): a 4-byte encapsulation header whose second byte's bit 0 says little-endian; then,
aligned from the end of that header, ``header.stamp`` (int32 sec, uint32 nanosec),
``header.frame_id`` (uint32 length counting its NUL, the bytes), padding to 4, and
``polygon.points`` (uint32 count, then count × three float32).
"""

from __future__ import annotations

import struct

#: The default bound of the nodes' ``max_polygon_points``: a snake has tens to a few hundred
#: points (the tracker's refined outlines), so 2000 leaves room for any real object.
DEFAULT_MAX_POLYGON_POINTS = 2000

_ENCAPSULATION = 4
_POINT_BYTES = 12


def polygon_point_count(data: bytes) -> int:
    """How many points the serialized PolygonStamped ``data`` holds.

    Raises ValueError when ``data`` is too short for what it says it holds (not a
    PolygonStamped in this layout).
    """
    if len(data) < _ENCAPSULATION + 16:
        raise ValueError(f'{len(data)} bytes is too short for a PolygonStamped')
    order = '<' if data[1] & 1 else '>'
    (frame_id_length,) = struct.unpack_from(order + 'I', data, _ENCAPSULATION + 8)
    offset = 12 + frame_id_length
    offset += -offset % 4  # aligned relative to the end of the encapsulation header
    if _ENCAPSULATION + offset + 4 > len(data):
        raise ValueError(f'frame_id of {frame_id_length} bytes does not fit in {len(data)} bytes')
    (count,) = struct.unpack_from(order + 'I', data, _ENCAPSULATION + offset)
    if _ENCAPSULATION + offset + 4 + count * _POINT_BYTES > len(data):
        raise ValueError(f'{count} points do not fit in {len(data)} bytes')
    return int(count)
