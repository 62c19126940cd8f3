"""A ``PolygonStamped`` subscription that drops oversize polygons before deserializing them.

The supervisor, the contact monitor and the tracker's ``snakes/<object>/init`` all take
polygons from the graph, where anyone may publish. A flood of 10 000-point polygons made the
supervisor fall from one command a frame to about 10 Hz: rclpy spends some 20 ms turning each
one into Python objects, before any geometry. So the subscription is raw: the point count is
read off the serialized bytes (:func:`grasp_common.polygon_wire.polygon_point_count`), a
polygon over the node's ``max_polygon_points`` is dropped there and counted, with one warning
per topic per 5 s (:class:`grasp_common.log_throttle.LogThrottle`), and only the
others are deserialized and handed to the callback. ROS shell.
"""

from __future__ import annotations

from collections.abc import Callable
import time

from geometry_msgs.msg import PolygonStamped
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message

from grasp_common.log_throttle import LogThrottle
from grasp_common.polygon_wire import polygon_point_count

#: Polygons queued per topic until read: more than the QoS contract's 10, so that a burst of
#: foreign polygons on the topic (each dropped unread in microseconds) cannot push the
#: tracker's out of the queue before the executor reads them. Measured on the supervisor with
#: ten 10 000-point polygons after each frame's snake at 30 Hz: depth 10 lost about 40 % of
#: the frames, 50 none (900 dropped polygons a second: none lost either).
QUEUE_DEPTH = 50


class BoundedPolygonSubscription:
    """Subscribes ``topic`` on ``node`` (reliable, volatile, :data:`QUEUE_DEPTH` by default);
    ``callback(message)`` gets polygons of at most ``max_points()`` points (read at every
    message: the parameter may change); ``on_drop(why)`` hears of each one dropped."""

    def __init__(self, node: Node, topic: str, callback: Callable[[PolygonStamped], None],
                 max_points: Callable[[], int], warnings: LogThrottle,
                 on_drop: Callable[[str], None] | None = None,
                 qos: QoSProfile | int = QUEUE_DEPTH) -> None:
        self._node = node
        self._callback = callback
        self._max_points = max_points
        self._warnings = warnings
        self._on_drop = on_drop
        self.oversize = 0  # polygons dropped for having more than max_points() points
        self.unreadable = 0  # messages dropped for not being a readable PolygonStamped
        self.subscription = node.create_subscription(
            PolygonStamped, topic, self._on_raw, qos, raw=True)

    @property
    def topic_name(self) -> str:
        """The resolved name (namespace and remapping applied)."""
        return self.subscription.topic_name

    def destroy(self) -> None:
        self._node.destroy_subscription(self.subscription)

    def _on_raw(self, data: bytes) -> None:
        limit = self._max_points()
        try:
            count = polygon_point_count(data)
        except ValueError as error:
            self._drop(f'unreadable PolygonStamped ({error})', 'unreadable')
            return
        if count > limit:
            self._drop(f'{count} points, more than max_polygon_points {limit}', 'oversize')
            return
        try:
            message = deserialize_message(data, PolygonStamped)
        except Exception as error:  # bytes that are no PolygonStamped: dropped, not raised
            self._drop(f'cannot deserialize: {error}', 'unreadable')
            return
        self._callback(message)

    def _drop(self, why: str, kind: str) -> None:
        if kind == 'oversize':
            self.oversize += 1
        else:
            self.unreadable += 1
        key = f'{kind} {self.topic_name}'
        seen = self._warnings.total(key) + 1
        count = 'the first' if seen == 1 else f'{seen} in all'
        line = self._warnings.line(
            key, f'dropping {kind} polygons on {self.topic_name}: {why} ({count}; at most one '
                 f'warning per {self._warnings.period:g} s)', time.monotonic())
        if line is not None:
            self._node.get_logger().warning(line)
        if self._on_drop is not None:
            self._on_drop(why)
