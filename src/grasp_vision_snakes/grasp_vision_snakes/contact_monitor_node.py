"""ROS shell of the contact monitor: snakes in, pairwise distances out on ``contacts``.

Subscribes ``snakes/<object>`` for every object of the configured pairs and publishes, per
image stamp, one sensor_msgs/JointState: ``name`` "a|b", ``position`` the distance in px
(0 when touching or overlapping), ``velocity`` its rate in px/s (negative when closing),
stamped like the image. The logic is :class:`grasp_vision_snakes.algorithm.contacts.ContactMonitor`.
"""

from __future__ import annotations

from geometry_msgs.msg import PolygonStamped
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from grasp_common.polygons import InvalidPolygonError
from grasp_common.stamps import stamp_to_ns
from grasp_runtime import qos, run_node
from grasp_runtime.node_parameters import NodeParameters
from grasp_runtime.parameter_spec import ParameterSpec
from grasp_vision_snakes.algorithm.contacts import ContactMonitor, parse_pairs
from grasp_vision_snakes.messages import contacts_message, polygon_points

PARAMETERS = (
    ParameterSpec('objects', [], 'objects whose snakes to compare', kind='str_list',
                  read_only=True),
    ParameterSpec('pairs', [], 'pairs "a|b" to measure; empty: every pair of objects',
                  kind='str_list', read_only=True),
)


class ContactMonitorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('contact_monitor', **kwargs)
        parameters = NodeParameters(self, PARAMETERS)
        objects, pair_names = list(parameters['objects']), list(parameters['pairs'])
        self.monitor: ContactMonitor | None = None
        try:
            self.monitor = ContactMonitor(parse_pairs(pair_names, objects))
        except ValueError as error:
            self.get_logger().error(f'not measuring contacts: {error}')
        self.publisher = self.create_publisher(JointState, 'contacts', qos.DEFAULT)
        if self.monitor is not None:
            for name in self.monitor.objects:
                self.create_subscription(
                    PolygonStamped, f'snakes/{name}',
                    lambda message, name=name: self._on_snake(name, message), qos.DEFAULT,
                )

    def _on_snake(self, name: str, message: PolygonStamped) -> None:
        try:
            polygon = polygon_points(message)
        except InvalidPolygonError as error:
            self.get_logger().error(f'ignoring snakes/{name}: {error}',
                                    throttle_duration_sec=5.0)
            return
        stamp = stamp_to_ns(message.header.stamp)
        for frame in self.monitor.add(name, stamp, polygon):
            header = Header(stamp=Time(nanoseconds=frame.stamp_ns).to_msg(),
                            frame_id=message.header.frame_id)
            self.publisher.publish(contacts_message(frame, header))


def main(args: list[str] | None = None) -> None:
    run_node(ContactMonitorNode, args)


if __name__ == '__main__':
    main()
