"""Tracker results to ROS messages and back: shared by the nodes and ``track_bag``.

Imports message types only (no rclpy), so offline tools build the very same messages.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point32, PolygonStamped
import numpy as np
from sensor_msgs.msg import CompressedImage, Image, JointState
from std_msgs.msg import Header

from grasp_common.polygons import Points, as_polygon
from grasp_vision_snakes.algorithm.contacts import ContactFrame
from grasp_vision_snakes.algorithm.tracker import ObjectResult
from grasp_vision_snakes.image_codec import ImageDecodeError, compressed_to_rgb, image_to_rgb

STATUS_PREFIX = 'snake_tracker/'


def polygon_message(points: Points, header: Header) -> PolygonStamped:
    message = PolygonStamped(header=header)
    # tolist() gives Python floats: three times faster than converting numpy scalars
    message.polygon.points = [Point32(x=x, y=y) for x, y in np.asarray(points, float).tolist()]
    return message


def polygon_points(message: PolygonStamped) -> Points:
    """The (N, 2) points of a polygon message; raises InvalidPolygonError when unusable."""
    return as_polygon([(p.x, p.y) for p in message.polygon.points])


def status_message(results: list[ObjectResult], header: Header) -> DiagnosticArray:
    """One DiagnosticStatus per object: OK tracking, WARN degraded, ERROR lost."""
    array = DiagnosticArray(header=header)
    for result in results:
        values = {
            'iterations': str(result.iterations),
            'points_moved': str(result.points_moved),
            'points': str(0 if result.polygon is None else len(result.polygon)),
            'area': f'{result.area:.1f}',
            'energy': f'{result.energy:.4f}',
            'colour_fraction': f'{result.colour_fraction:.3f}',
            'edge_fraction': f'{result.edge_fraction:.3f}',
            'band_fraction': f'{result.band_fraction:.3f}',
            'appearance': result.appearance,
        }
        array.status.append(DiagnosticStatus(
            level=bytes([int(result.level)]),
            name=STATUS_PREFIX + result.name,
            message=result.message,
            hardware_id=result.name,
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        ))
    return array


def contacts_message(frame: ContactFrame, header: Header) -> JointState:
    """/contacts: name "a|b", position = distance (px), velocity = its rate (px/s)."""
    return JointState(
        header=header,
        name=[c.pair for c in frame.contacts],
        position=[c.distance for c in frame.contacts],
        velocity=[c.rate for c in frame.contacts],
        effort=[],
    )


def image_message_to_rgb(message: Image | CompressedImage) -> np.ndarray:
    """(H, W, 3) uint8 RGB from an Image or CompressedImage; ImageDecodeError otherwise."""
    if isinstance(message, CompressedImage):
        return compressed_to_rgb(message.format, bytes(message.data))
    if isinstance(message, Image):
        return image_to_rgb(message.encoding, message.width, message.height, message.step,
                            bytes(message.data), message.is_bigendian)
    raise ImageDecodeError(f'not an image message: {type(message).__name__}')


def rgb_image_message(rgb: np.ndarray, header: Header) -> Image:
    height, width = rgb.shape[:2]
    message = Image(header=header, height=height, width=width, encoding='rgb8',
                    is_bigendian=0, step=width * 3)
    message.data = np.ascontiguousarray(rgb, dtype=np.uint8).tobytes()
    return message
