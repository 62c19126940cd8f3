"""A recorded run as numbers: the bag's messages decoded into time series (no ROS here).

Messages are decoded with rosbags' typestore (ROS 2 Jazzy types), so a report can be made
anywhere, from any bag of the graph. Every series keeps both times a message has: its
header stamp (the camera frame it belongs to: ARCHITECTURE.md's stamps propagate) and its
log time (when the recorder received it). Images are not loaded here (a run holds many
megabytes of them): :func:`iter_images` streams the few that are wanted, raw
(``sensor_msgs/Image``) or compressed (``sensor_msgs/CompressedImage``, as the demo records
the camera by default).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
import functools
import json
from pathlib import Path

import numpy as np

from grasp_bags.reader import BagReader
from grasp_bringup.plan import COMPRESSED_CAMERA_TOPIC, RAW_CAMERA_TOPIC
from grasp_common.qos import IMAGE_TYPES
from grasp_common.stamps import NS_PER_S, stamp_to_ns
from grasp_vision_snakes.image_codec import ImageDecodeError, compressed_to_rgb, image_to_rgb

SNAKE_PREFIX = '/snakes/'
TRUTH_PREFIX = '/sim/ground_truth/'
NON_OBJECT_SNAKE_TOPICS = ('/snakes/status', '/snakes/debug_image')
POLYGON_TYPE = 'geometry_msgs/msg/PolygonStamped'
# The camera's frames, as the demo records them (raw first: lossless when a bag has both).
CAMERA_TOPICS = (RAW_CAMERA_TOPIC, COMPRESSED_CAMERA_TOPIC)
# Written by the demo beside the bag: when the middleware received each command.
PROBE_FILE = 'latency_probe.json'


@functools.lru_cache(maxsize=1)
def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


@dataclass
class PolygonTrack:
    """One object's polygons by frame stamp: (log time, (N, 2) points)."""

    by_stamp: dict[int, tuple[int, np.ndarray]] = field(default_factory=dict)

    def stamps(self) -> np.ndarray:
        return np.array(sorted(self.by_stamp), dtype=np.int64)


@dataclass
class JointSamples:
    """A JointState topic: per message its log time, stamp, and a value per name."""

    log_ns: list[int] = field(default_factory=list)
    stamp_ns: list[int] = field(default_factory=list)
    values: list[dict[str, float]] = field(default_factory=list)
    rates: list[dict[str, float]] = field(default_factory=list)

    def names(self) -> list[str]:
        seen: dict[str, None] = {}
        for value in self.values:
            seen.update(dict.fromkeys(value))
        return list(seen)


@dataclass
class RunData:
    """Everything a report needs from one bag, images aside."""

    path: Path
    topics: dict[str, str] = field(default_factory=dict)  # topic → type
    counts: dict[str, int] = field(default_factory=dict)
    phases: list[tuple[int, str]] = field(default_factory=list)  # (log ns, phase)
    supervisor: list[tuple[int, int, str, dict[str, str]]] = field(default_factory=list)
    snakes: dict[str, PolygonTrack] = field(default_factory=dict)
    truth: dict[str, PolygonTrack] = field(default_factory=dict)
    contacts: JointSamples = field(default_factory=JointSamples)
    commands: JointSamples = field(default_factory=JointSamples)
    states: JointSamples = field(default_factory=JointSamples)
    z_commands: list[tuple[int, float]] = field(default_factory=list)
    tracker_levels: dict[int, dict[str, int]] = field(default_factory=dict)  # stamp → obj → level
    tracker_log_ns: dict[int, int] = field(default_factory=dict)
    image_stamps: dict[int, int] = field(default_factory=dict)  # stamp → log ns
    camera_topic: str | None = None  # where the camera frames are (CAMERA_TOPICS)
    camera: list[dict[str, str]] = field(default_factory=list)  # camera diagnostics values
    # topic → [(stamp ns, receipt ns)] from the demo's latency probe, if the run has one
    probe: dict[str, list[tuple[int, int]]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def objects(self) -> list[str]:
        """Tracked objects, in the order the tracker reports them (truth ones after)."""
        names = list(self.snakes)
        return names + [n for n in self.truth if n not in names]

    def _camera_value(self, key: str, empty_counts: bool = False) -> str | None:
        """The camera's latest ``key`` on /diagnostics (an empty one too if ``empty_counts``)."""
        for values in reversed(self.camera):
            if values.get(key) or (empty_counts and key in values):
                return values[key]
        return None

    @property
    def scenario(self) -> str | None:
        return self._camera_value('scenario')

    @property
    def look(self) -> str | None:
        """The simulated camera's look (``flat``, ``realistic``); None before it said."""
        return self._camera_value('look')

    @property
    def seed(self) -> str | None:
        return self._camera_value('seed', empty_counts=True)

    def start_ns(self) -> int | None:
        """The log time of the first message (the time origin of the plots)."""
        times = [t for t, _ in self.phases] + self.states.log_ns + list(self.image_stamps.values())
        times += [t for track in self.truth.values() for t, _ in track.by_stamp.values()]
        return min(times) if times else None


def _points(polygon) -> np.ndarray:
    return np.array([[p.x, p.y] for p in polygon.points], dtype=float).reshape(-1, 2)


def _joint(samples: JointSamples, log_ns: int, message, field_name: str) -> None:
    values = list(getattr(message, field_name))
    if len(values) != len(message.name):
        return
    samples.log_ns.append(log_ns)
    samples.stamp_ns.append(stamp_to_ns(message.header.stamp))
    samples.values.append({n: float(v) for n, v in zip(message.name, values, strict=True)})
    velocity = list(message.velocity)
    samples.rates.append({n: float(v) for n, v in zip(message.name, velocity, strict=True)}
                         if len(velocity) == len(message.name) else {})


def load_run(path: str | Path) -> RunData:
    """Decode every message of the bag except images. Raises ``BagError`` if unreadable."""
    reader = BagReader(path)
    data = RunData(Path(path))
    data.notes += reader.notes + reader.warnings
    for info in reader.topics:
        data.topics[info.topic] = info.msgtype
        data.counts[info.topic] = info.count
    wanted = [t for t, m in data.topics.items() if m not in IMAGE_TYPES]
    store = _typestore()
    undecodable: dict[str, int] = {}
    for raw in reader.messages(wanted):
        try:
            message = store.deserialize_cdr(raw.data, raw.msgtype)
        except Exception:  # a type this typestore lacks, or a damaged message
            undecodable[raw.topic] = undecodable.get(raw.topic, 0) + 1
            continue
        _add(data, raw.topic, raw.msgtype, raw.log_time_ns, message)
    data.camera_topic = next((t for t in CAMERA_TOPICS if t in data.topics), None)
    if data.camera_topic is not None:
        for raw in reader.messages([data.camera_topic]):
            data.image_stamps[_image_stamp(raw.data)] = raw.log_time_ns
    for topic, count in undecodable.items():
        data.notes.append(f'{topic}: {count} messages could not be decoded')
    data.phases.sort()
    data.supervisor.sort(key=lambda s: s[0])
    for samples in (data.contacts, data.commands, data.states):
        _sort_samples(samples)
    data.z_commands.sort()
    data.probe = load_probe(Path(path).parent / PROBE_FILE)
    return data


def load_probe(path: Path) -> dict[str, list[tuple[int, int]]]:
    """The demo's latency probe (``{topic: [(stamp, receipt), ...]}``); {} if none."""
    try:
        document = json.loads(Path(path).read_text())
        return {str(topic): [(int(s), int(r)) for s, r in rows]
                for topic, rows in document['topics'].items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def _image_stamp(cdr: bytes) -> int:
    """The header stamp of a serialised Image or CompressedImage, read without decoding its
    pixels (both begin with their header).

    CDR: 4 bytes of encapsulation, then the header's stamp (int32 sec, uint32 nanosec).
    """
    order = 'little' if cdr[1] == 1 else 'big'
    sec = int.from_bytes(cdr[4:8], order, signed=True)
    nanosec = int.from_bytes(cdr[8:12], order)
    return sec * NS_PER_S + nanosec


def _sort_samples(samples: JointSamples) -> None:
    order = np.argsort(np.array(samples.log_ns, dtype=np.int64), kind='stable')
    for name in ('log_ns', 'stamp_ns', 'values', 'rates'):
        items = getattr(samples, name)
        setattr(samples, name, [items[i] for i in order])


def _add(data: RunData, topic: str, msgtype: str, log_ns: int, message) -> None:
    if topic == '/supervisor/phase':
        data.phases.append((log_ns, message.data))
    elif topic == '/supervisor/status':
        for status in message.status:
            if status.name == 'supervisor':
                data.supervisor.append((log_ns, int(status.level), status.message,
                                        {v.key: v.value for v in status.values}))
    elif topic == '/snakes/status':
        levels = {s.hardware_id: int(s.level) for s in message.status
                  if s.name.startswith('snake_tracker/')}
        data.tracker_levels[stamp_to_ns(message.header.stamp)] = levels
        data.tracker_log_ns[stamp_to_ns(message.header.stamp)] = log_ns
    elif msgtype == POLYGON_TYPE and topic.startswith(TRUTH_PREFIX):
        name = topic[len(TRUTH_PREFIX):]
        track = data.truth.setdefault(name, PolygonTrack())
        track.by_stamp[stamp_to_ns(message.header.stamp)] = (log_ns, _points(message.polygon))
    elif (msgtype == POLYGON_TYPE and topic.startswith(SNAKE_PREFIX)
          and topic.count('/') == 2 and topic not in NON_OBJECT_SNAKE_TOPICS):
        name = topic[len(SNAKE_PREFIX):]
        track = data.snakes.setdefault(name, PolygonTrack())
        track.by_stamp[stamp_to_ns(message.header.stamp)] = (log_ns, _points(message.polygon))
    elif topic == '/contacts':
        _joint(data.contacts, log_ns, message, 'position')
    elif topic == '/fma/command':
        _joint(data.commands, log_ns, message, 'effort')
    elif topic == '/fma/state':
        _joint(data.states, log_ns, message, 'effort')
    elif topic == '/arm/z_command':
        data.z_commands.append((log_ns, float(message.data)))
    elif topic == '/diagnostics':
        for status in message.status:
            if status.name.startswith('camera'):
                data.camera.append({v.key: v.value for v in status.values})


def _rgb(message, msgtype: str) -> np.ndarray:
    if msgtype == 'sensor_msgs/msg/CompressedImage':
        return compressed_to_rgb(message.format, message.data.tobytes())
    return image_to_rgb(message.encoding, message.width, message.height, message.step,
                        message.data.tobytes(), message.is_bigendian)


def iter_images(path: str | Path, topic: str,
                stamps: Iterable[int] | None = None) -> Iterator[tuple[int, int, np.ndarray]]:
    """(stamp ns, log ns, RGB image) of ``topic`` (Image or CompressedImage), only the given
    stamps if any, in bag order.

    Images that cannot be decoded are skipped.
    """
    wanted = None if stamps is None else set(stamps)
    store = _typestore()
    for raw in BagReader(path).messages([topic]):
        if raw.msgtype not in IMAGE_TYPES:
            continue
        if wanted is not None and _image_stamp(raw.data) not in wanted:
            continue
        message = store.deserialize_cdr(raw.data, raw.msgtype)
        try:
            rgb = _rgb(message, raw.msgtype)
        except ImageDecodeError:
            continue
        yield stamp_to_ns(message.header.stamp), raw.log_time_ns, rgb
