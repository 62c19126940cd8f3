"""What a bag holds, as this package hands it out: topics with their types and offered QoS,
and raw (CDR) messages with their log time; the error every reader and writer raises."""

from __future__ import annotations

from dataclasses import dataclass

from rosbags.interfaces import Qos

STORAGE_SUFFIXES = ('.mcap', '.db3')


class BagError(RuntimeError):
    """A bag that cannot be read or written (missing, not a ROS 2 bag, corrupt, exists)."""


@dataclass(frozen=True)
class RawMessage:
    topic: str
    msgtype: str  # 'pkg/msg/Type'
    log_time_ns: int
    data: bytes  # CDR, with its encapsulation header


@dataclass(frozen=True)
class TopicInfo:
    topic: str
    msgtype: str
    count: int
    offered_qos: tuple[Qos, ...] = ()  # as recorded; empty when the bag does not say


def normalise_type(name: str) -> str:
    """'sensor_msgs/Image' (older bags) → 'sensor_msgs/msg/Image'."""
    parts = name.split('/')
    return f'{parts[0]}/msg/{parts[1]}' if len(parts) == 2 else name


def normalise_topic(name: str) -> str:
    """'camera/image_raw' (some recorders) → '/camera/image_raw'."""
    return name if name.startswith('/') else '/' + name
