"""ROS shell of the contact monitor: snakes in, pairwise distances out on ``contacts``.

Subscribes ``snakes/<object>`` for every object of the configured pairs and publishes, per
image stamp, one sensor_msgs/JointState: ``name`` "a|b", ``position`` the distance in px
(0 when touching or overlapping), ``velocity`` its rate in px/s (negative when closing),
stamped like the image. The logic is :class:`grasp_vision_snakes.algorithm.contacts.ContactMonitor`.

Without ``objects`` and ``pairs`` it measures every pair of the objects being tracked: every
``discovery_period_s`` it looks for PolygonStamped topics with a publisher directly under its
resolved ``snakes`` namespace (:func:`grasp_vision_snakes.snake_topics.snake_objects`),
subscribes to the new ones, adds an object to the pairs when its first polygon arrives and
removes it when its topic has no publisher left. Polygons over ``max_polygon_points`` are
dropped before they are deserialized (:mod:`grasp_runtime.bounded_polygons`).
"""

from __future__ import annotations

from functools import partial

from geometry_msgs.msg import PolygonStamped
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from grasp_common.log_throttle import LogThrottle
from grasp_common.polygon_wire import DEFAULT_MAX_POLYGON_POINTS
from grasp_common.polygons import InvalidPolygonError
from grasp_common.stamps import stamp_to_ns
from grasp_runtime import qos, run_node
from grasp_runtime.bounded_polygons import BoundedPolygonSubscription
from grasp_runtime.node_parameters import NodeParameters
from grasp_runtime.parameter_spec import ParameterSpec
from grasp_vision_snakes.algorithm.contacts import ContactFrame, ContactMonitor, parse_pairs
from grasp_vision_snakes.messages import contacts_message, polygon_points
from grasp_vision_snakes.snake_topics import snake_objects

PARAMETERS = (
    ParameterSpec('objects', [], 'objects whose snakes to compare; with pairs also empty: '
                  'every object whose snakes/<object> topic is published', kind='str_list',
                  read_only=True),
    ParameterSpec('pairs', [], 'pairs "a|b" to measure; empty: every pair of objects',
                  kind='str_list', read_only=True),
    ParameterSpec('discovery_period_s', 1.0, 'without objects and pairs: how often to look '
                  'for snakes/<object> topics (s)', 0.1, 60.0, read_only=True),
    ParameterSpec('max_polygon_points', DEFAULT_MAX_POLYGON_POINTS, 'a snakes/<object> '
                  'polygon with more points is dropped unread (counted, one warning per topic '
                  'per 5 s)', 3, 1_000_000),
)


class ContactMonitorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('contact_monitor', **kwargs)
        self.parameters = NodeParameters(self, PARAMETERS)
        objects, pair_names = list(self.parameters['objects']), list(self.parameters['pairs'])
        self.discovering = not objects and not pair_names
        self.monitor: ContactMonitor | None = None
        self.subscriptions_by_object: dict[str, BoundedPolygonSubscription] = {}
        self._dropped = LogThrottle(period=5.0)
        self._frame_id = ''  # the camera's, from the polygons
        self.publisher = self.create_publisher(JointState, 'contacts', qos.DEFAULT)
        if self.discovering:
            self.monitor = ContactMonitor.every_pair()
            self.snakes_namespace = self.resolve_topic_name('snakes')
            period = self.parameters['discovery_period_s']
            self.get_logger().info(
                f'no objects or pairs given: measuring every pair of the objects published '
                f'under {self.snakes_namespace}/ (looking every {period:g} s)')
            self._discover()
            self.create_timer(period, self._discover)
            return
        try:
            self.monitor = ContactMonitor(parse_pairs(pair_names, objects))
        except ValueError as error:
            self.get_logger().error(f'not measuring contacts: {error}')
            return
        for name in self.monitor.objects:
            self._subscribe(name, f'snakes/{name}')
        self.get_logger().info(f'measuring {", ".join(f"{a}|{b}" for a, b in self.monitor.pairs)}')

    @property
    def oversize_dropped(self) -> int:
        """Polygons dropped for having more than ``max_polygon_points`` points."""
        return sum(s.oversize for s in self.subscriptions_by_object.values())

    def _subscribe(self, name: str, topic: str) -> None:
        self.subscriptions_by_object[name] = BoundedPolygonSubscription(
            self, topic, partial(self._on_snake, name),
            max_points=lambda: self.parameters['max_polygon_points'], warnings=self._dropped)

    def _discover(self) -> None:
        """Subscribe to snake topics that appeared; stop measuring those without publisher."""
        assert self.monitor is not None
        found = snake_objects(self.get_topic_names_and_types(), self.snakes_namespace,
                              self.count_publishers)
        new = [n for n in found if n not in self.subscriptions_by_object]
        for name in new:
            self._subscribe(name, found[name])
        if new:
            self.get_logger().info(
                f'discovered {", ".join(found[n] for n in new)}; measuring pairs of '
                f'{", ".join(found)} (each once its first polygon arrives)')
        for name in [n for n in self.monitor.objects if n not in found]:
            self.get_logger().info(f'{self.subscriptions_by_object[name].topic_name} has no '
                                   f'publisher any more: {name} is no longer measured')
            self._publish(self.monitor.remove_object(name))

    def _on_snake(self, name: str, message: PolygonStamped) -> None:
        assert self.monitor is not None
        try:
            polygon = polygon_points(message)
        except InvalidPolygonError as error:
            self.get_logger().error(f'ignoring snakes/{name}: {error}',
                                    throttle_duration_sec=5.0)
            return
        if self.monitor.every and name not in self.monitor.objects:
            pairs = self.monitor.add_object(name)
            if pairs:
                self.get_logger().info(
                    f'measuring {", ".join(f"{a}|{b}" for a, b in pairs)}')
        self._frame_id = message.header.frame_id
        self._publish(self.monitor.add(name, stamp_to_ns(message.header.stamp), polygon))

    def _publish(self, frames: list[ContactFrame]) -> None:
        for frame in frames:
            header = Header(stamp=Time(nanoseconds=frame.stamp_ns).to_msg(),
                            frame_id=self._frame_id)
            self.publisher.publish(contacts_message(frame, header))


def main(args: list[str] | None = None) -> None:
    run_node(ContactMonitorNode, args)


if __name__ == '__main__':
    main()
