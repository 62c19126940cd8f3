"""rclpy QoS profiles to and from the rosbags ``Qos`` tuples that bags store (ROS shell).

Policies are matched by name: the numbering of liveliness differs between rmw and rosbag2.
"""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from grasp_bags.qos import INFINITE
from grasp_common.stamps import NS_PER_S, ns_to_sec_nanosec

_INFINITE_NS = INFINITE.sec * NS_PER_S + INFINITE.nsec


def _by_name(value, target):
    try:
        return target[value.name]
    except KeyError:
        return target['UNKNOWN']


def _time(duration: Duration) -> QosTime:
    nanoseconds = duration.nanoseconds
    if nanoseconds <= 0 or nanoseconds >= _INFINITE_NS:
        return INFINITE  # rmw reports "default" as 0 and "infinite" as the maximum
    sec, nsec = ns_to_sec_nanosec(nanoseconds)
    return QosTime(sec=sec, nsec=nsec)


def to_bag_qos(profile: QoSProfile) -> Qos:
    """What a publisher offers (from ``get_publishers_info_by_topic``), as a bag stores it."""
    return Qos(
        history=_by_name(profile.history, QosHistory),
        depth=int(profile.depth),
        reliability=_by_name(profile.reliability, QosReliability),
        durability=_by_name(profile.durability, QosDurability),
        deadline=_time(profile.deadline),
        lifespan=_time(profile.lifespan),
        liveliness=_by_name(profile.liveliness, QosLiveliness),
        liveliness_lease_duration=_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def to_rclpy_qos(qos: Qos) -> QoSProfile:
    """A profile for a publisher or subscription: history, depth, reliability, durability.

    Deadline, lifespan and liveliness stay at their defaults: a replay or a recorder
    should not impose the recorded ones (rosbag2 does the same).
    """
    history = HistoryPolicy.KEEP_ALL if qos.history == QosHistory.KEEP_ALL \
        else HistoryPolicy.KEEP_LAST
    return QoSProfile(
        history=history,
        depth=max(1, int(qos.depth)),
        reliability=_by_name(qos.reliability, ReliabilityPolicy),
        durability=_by_name(qos.durability, DurabilityPolicy),
        liveliness=LivelinessPolicy.SYSTEM_DEFAULT,
    )
