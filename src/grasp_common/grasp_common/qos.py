"""The workspace's QoS contract (docs/architecture.md) as plain data, in one place.

Nodes turn these into rclpy profiles (:mod:`grasp_runtime.qos`); the bag tools turn them
into the rosbags ``Qos`` a ``metadata.yaml`` records (:mod:`grasp_bags.qos`). Kept free of
both so that the contract is one table that neither side can drift from.
"""

from __future__ import annotations

from dataclasses import dataclass

IMAGE_TYPES: tuple[str, ...] = ('sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage')


@dataclass(frozen=True)
class TopicQos:
    """History keep-last ``depth``; reliable or best effort; volatile or transient-local."""

    depth: int
    reliable: bool = True
    transient_local: bool = False


#: Camera images (and the debug image) are published reliable, depth 5.
IMAGES = TopicQos(depth=5)
#: Image subscribers take sensor-data QoS (rclpy's ``qos_profile_sensor_data``): best
#: effort, depth 5, so a slow subscriber gets the freshest frames and never a backlog.
SENSOR_DATA = TopicQos(depth=5, reliable=False)
#: The tracker, the loop's image subscriber, keeps the newest two frames: best effort, depth 2.
#: With depth 5 a tracker slower than the camera for a while worked its way through the five
#: frames queued, each five frames old: measured at 60 Hz on a busy machine, frames arrived in
#: its callback 85 ms after their stamps. With depth 1 every stall of the tracker's process
#: longer than a frame lost a frame: at 60 Hz beside a busy process 30-66 frames of ~1150 were
#: never tracked, against 1-8 with depth 2, whose latency was no worse (median 8.8-9.9 against
#: 11.9-17.1 ms, p95 17-29 against 28-36 ms; ``bench/live_loop.py``, three runs of each, taking
#: turns). A frame waits at most one frame behind the newest.
LATEST_FRAME = TopicQos(depth=2, reliable=False)
#: Everything else: reliable, depth 10.
DEFAULT = TopicQos(depth=10)
#: Latched state (``/supervisor/phase``): a late subscriber gets the last value at once.
LATCHED = TopicQos(depth=1, transient_local=True)


def publisher_default(msgtype: str) -> TopicQos:
    """What a workspace publisher of ``msgtype`` offers: :data:`IMAGES` for images,
    :data:`DEFAULT` otherwise (a bag without recorded QoS is replayed with this)."""
    return IMAGES if msgtype in IMAGE_TYPES else DEFAULT
