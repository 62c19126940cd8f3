"""The workspace's QoS contract (:mod:`grasp_common.qos`) as rclpy profiles (ROS shell).

``create_publisher(Image, 'camera/image_raw', qos.IMAGES)``: every node takes its profiles
from here, so the contract in docs/architecture.md is the one the graph runs with.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from grasp_common import qos as contract


def profile(topic_qos: contract.TopicQos) -> QoSProfile:
    """The rclpy profile of one entry of the contract."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=topic_qos.depth,
        reliability=ReliabilityPolicy.RELIABLE if topic_qos.reliable
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if topic_qos.transient_local
        else DurabilityPolicy.VOLATILE,
    )


IMAGES = profile(contract.IMAGES)
SENSOR_DATA = profile(contract.SENSOR_DATA)
LATEST_FRAME = profile(contract.LATEST_FRAME)
DEFAULT = profile(contract.DEFAULT)
LATCHED = profile(contract.LATCHED)
