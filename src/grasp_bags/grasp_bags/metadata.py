"""``metadata.yaml`` (rosbag2 version 9) of what a bag's storage files hold (no ROS here).

One builder for the recorder (:class:`grasp_bags.writer.BagWriter`, as it closes a bag) and
for ``bag_record --repair`` (from the files of a recording that was never closed), so that a
repaired bag says exactly what a cleanly closed one would have said.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from rosbags.interfaces import Qos

from grasp_bags.definitions import type_hash
from grasp_bags.qos import default_qos, qos_to_dict


@dataclass
class TopicEntry:
    """One topic of the bag: type, the QoS its publishers offered, messages in all files."""

    topic: str
    msgtype: str
    offered_qos: tuple[Qos, ...] = ()
    count: int = 0
    type_hash: str = ''  # RIHS01; computed from the type when empty


@dataclass
class FileEntry:
    """One storage file: its name in the directory, its count, first and last log time (ns)."""

    name: str
    count: int = 0
    start: int | None = None
    end: int | None = None

    def add(self, log_time_ns: int) -> None:
        self.count += 1
        self.start = log_time_ns if self.start is None else min(self.start, log_time_ns)
        self.end = log_time_ns if self.end is None else max(self.end, log_time_ns)


def bag_metadata(topics: Sequence[TopicEntry], files: Sequence[FileEntry]) -> dict:
    """The ``metadata.yaml`` document (MCAP storage, CDR, no rosbag2-level compression)."""
    starts = [f.start for f in files if f.start is not None]
    ends = [f.end for f in files if f.end is not None]
    start = min(starts) if starts else 0
    return {'rosbag2_bagfile_information': {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': (max(ends) - start) if ends else 0},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f.count for f in files),
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t.topic, 'type': t.msgtype, 'serialization_format': 'cdr',
                'offered_qos_profiles': [qos_to_dict(q) for q in
                                         (t.offered_qos or (default_qos(t.msgtype),))],
                'type_description_hash': t.type_hash or type_hash(t.msgtype),
             }, 'message_count': t.count}
            for t in topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f.name for f in files],
        'files': [
            {'path': f.name,
             'starting_time': {'nanoseconds_since_epoch': f.start or 0},
             'duration': {'nanoseconds': _span(f.start, f.end)},
             'message_count': f.count}
            for f in files
        ],
        'custom_data': {},
        'ros_distro': 'jazzy',
    }}


def _span(start: int | None, end: int | None) -> int:
    """Nanoseconds from the first to the last message of a file (0 when it has none)."""
    return end - start if start is not None and end is not None else 0
