"""``geometry_msgs/PolygonStamped`` as CDR bytes: its point count read off them, and the
bytes written straight from an (N, 2) array; the stamp of any message that begins with a
``std_msgs/Header``.

Reading the count: a node can refuse an oversize polygon before rclpy turns it into Python
objects: with the PyPI rclpy here, deserializing a 10 000-point polygon takes about 20 ms (a
snake of a hundred points, 0.2 ms), so a flood of them would stall a node even if it dropped
each one in its callback. Reading the count costs a few microseconds, whatever the size.

Writing the bytes: rclpy publishes ``bytes`` as they are (``Publisher.publish`` of a
serialized message). A polygon message of 84 points built from Point32 objects and
published costs 0.54 ms of CPU, its bytes from numpy and published 0.20 ms (0.83 and 0.37
in a slower spell: ``python bench/loop_costs.py --parts polygon``), and the loop publishes
six a frame (the camera's truth, the tracker's snakes). No ROS here.

The layout (XCDR1 and XCDR2 alike: the type is final and nothing in it is wider than 4
bytes): a 4-byte encapsulation header whose second byte's bit 0 says little-endian; then,
aligned from the end of that header, ``header.stamp`` (int32 sec, uint32 nanosec),
``header.frame_id`` (uint32 length counting its NUL, the bytes), padding to 4, and
``polygon.points`` (uint32 count, then count × three float32).
"""

from __future__ import annotations

import struct
from typing import Protocol

import numpy as np

from grasp_common.stamps import Stamp

#: The default bound of the nodes' ``max_polygon_points``: a snake has tens to a few hundred
#: points (the tracker's refined outlines), so 2000 leaves room for any real object.
DEFAULT_MAX_POLYGON_POINTS = 2000

_ENCAPSULATION = 4
_POINT_BYTES = 12
#: XCDR1, little-endian: what Fast DDS and rclpy write for a ROS 2 message.
_CDR_LITTLE_ENDIAN = bytes([0, 1, 0, 0])


def header_stamp(data: bytes) -> tuple[int, int]:
    """(sec, nanosec) of a serialized message whose first field is a ``std_msgs/Header``
    (Image, CameraInfo, JointState, PolygonStamped, ...): its first 8 bytes after the
    encapsulation header. Raises ValueError when ``data`` is too short to hold them."""
    if len(data) < _ENCAPSULATION + 8:
        raise ValueError(f'{len(data)} bytes is too short for a message with a header')
    order = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', data, _ENCAPSULATION)
    return int(sec), int(nanosec)


class Header(Protocol):
    """What is read of a ``std_msgs/Header`` (the message itself, or any such object)."""

    stamp: Stamp
    frame_id: str


def polygon_stamped_bytes(points: np.ndarray, header: Header) -> bytes:
    """The CDR bytes of a PolygonStamped with these (N, 2) or (N, 3) points (z = 0 for
    (N, 2)) and ``header``, as rclpy's ``serialize_message`` writes them (little-endian)."""
    xy = np.asarray(points, dtype=np.float32)
    if xy.ndim != 2 or xy.shape[1] not in (2, 3):
        raise ValueError(f'points of shape {xy.shape}: (N, 2) or (N, 3) expected')
    xyz = np.zeros((len(xy), 3), '<f4')
    xyz[:, :xy.shape[1]] = xy
    name = header.frame_id.encode() + b'\0'
    head = struct.pack('<iII', header.stamp.sec, header.stamp.nanosec, len(name)) + name
    head += b'\0' * (-len(head) % 4)
    return b''.join((_CDR_LITTLE_ENDIAN, head, struct.pack('<I', len(xyz)), xyz.tobytes()))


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
