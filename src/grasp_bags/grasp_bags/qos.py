"""QoS in bags: the profiles ``metadata.yaml`` records (rosbags ``Qos`` tuples), the
workspace's defaults for topics recorded without any, and which profile to record or play
a topic with, given what its publishers offered (no ROS here).

A subscription must be compatible with every publisher it should hear: a reliable one does
not match a best-effort publisher, a transient-local one does not match a volatile
publisher. A player should offer what the recording's publishers offered, so that the
subscribers that worked live work on the replay. The CLIs convert these profiles to and
from rclpy with :mod:`grasp_bags.rclpy_qos`.
"""

from __future__ import annotations

from collections.abc import Sequence

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2.metadata import parse_qos

from grasp_common.qos import publisher_default

# rmw's "infinite" duration (RMW_DURATION_INFINITE), as rosbag2 writes it.
INFINITE = QosTime(sec=9223372036, nsec=854775807)


def default_qos(msgtype: str) -> Qos:
    """What a workspace publisher offers (:mod:`grasp_common.qos`), as a bag records it."""
    contract = publisher_default(msgtype)
    return Qos(
        history=QosHistory.KEEP_LAST, depth=contract.depth,
        reliability=QosReliability.RELIABLE if contract.reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if contract.transient_local
        else QosDurability.VOLATILE,
        deadline=INFINITE, lifespan=INFINITE, liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=INFINITE, avoid_ros_namespace_conventions=False,
    )


def qos_to_dict(qos: Qos) -> dict:
    """One offered QoS profile as metadata version 9 writes it (names, not numbers)."""

    def time(value: QosTime) -> dict:
        return {'sec': int(value.sec), 'nsec': int(value.nsec)}

    return {
        'history': qos.history.name.lower(),
        'depth': int(qos.depth),
        'reliability': qos.reliability.name.lower(),
        'durability': qos.durability.name.lower(),
        'deadline': time(qos.deadline),
        'lifespan': time(qos.lifespan),
        'liveliness': qos.liveliness.name.lower(),
        'liveliness_lease_duration': time(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def recorded_qos(profiles) -> tuple[Qos, ...]:
    """Offered QoS from metadata (a list in v9, a YAML string before), () if unreadable."""
    try:
        return tuple(parse_qos(profiles or []))
    except Exception:  # a profile a newer or older rosbag2 wrote differently: not fatal
        return ()


RECORD_MIN_DEPTH = 10


def subscription_qos(offered: Sequence[Qos], msgtype: str) -> Qos:
    """A profile that matches all ``offered`` publishers and keeps up with them.

    Best effort as soon as one publisher is best effort (sensor-data publishers), reliable
    otherwise; transient-local only when every publisher offers it (then the recorder also
    gets what was published before it joined); depth at least 10 and at least each
    publisher's, so a burst is not dropped by the recorder's own queue.
    """
    profile = default_qos(msgtype)
    if not offered:
        return profile._replace(depth=max(profile.depth, RECORD_MIN_DEPTH))
    best_effort = any(q.reliability == QosReliability.BEST_EFFORT for q in offered)
    transient = all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    depth = max([RECORD_MIN_DEPTH, *(q.depth for q in offered
                                     if q.history == QosHistory.KEEP_LAST)])
    return profile._replace(
        history=QosHistory.KEEP_LAST, depth=depth,
        reliability=QosReliability.BEST_EFFORT if best_effort else QosReliability.RELIABLE,
        durability=QosDurability.TRANSIENT_LOCAL if transient else QosDurability.VOLATILE,
    )


def publisher_qos(recorded: Sequence[Qos], msgtype: str, reliability: str = 'recorded') -> Qos:
    """The profile to play a topic with: what its publishers offered when it was recorded.

    Reliable only if every recorded publisher was (a best-effort one means its subscribers
    coped with loss), transient-local only if every one was, the largest recorded depth.
    Without recorded QoS: reliable, depth 5 for images and 10 otherwise (ARCHITECTURE.md).
    ``reliability`` = 'reliable' or 'best_effort' overrides what was recorded.
    """
    profile = default_qos(msgtype)
    if recorded:
        reliable = all(q.reliability == QosReliability.RELIABLE for q in recorded)
        transient = all(q.durability == QosDurability.TRANSIENT_LOCAL for q in recorded)
        depths = [q.depth for q in recorded if q.history == QosHistory.KEEP_LAST and q.depth > 0]
        profile = profile._replace(
            reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
            durability=QosDurability.TRANSIENT_LOCAL if transient else QosDurability.VOLATILE,
            depth=max(depths) if depths else profile.depth,
        )
    if reliability == 'reliable':
        profile = profile._replace(reliability=QosReliability.RELIABLE)
    elif reliability == 'best_effort':
        profile = profile._replace(reliability=QosReliability.BEST_EFFORT)
    elif reliability != 'recorded':
        raise ValueError(f'reliability {reliability!r}: recorded, reliable or best_effort')
    return profile


def describe(qos: Qos) -> str:
    """'reliable, transient_local, depth 5': for log lines."""
    return f'{qos.reliability.name.lower()}, {qos.durability.name.lower()}, depth {qos.depth}'
