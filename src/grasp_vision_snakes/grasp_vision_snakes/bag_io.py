"""Raw (CDR) messages from bags and into new ones, with rosbags and mcap (no ROS here).

Reading takes a rosbag2 directory (``metadata.yaml`` with MCAP or sqlite3 storage, split
bags included), a directory of ``.mcap`` files without ``metadata.yaml``, or a bare
``.mcap`` file. Messages come out as CDR bytes with their topic, type and log time, so the
caller deserialises them with whatever message classes it uses.

Writing produces a rosbag2 directory with MCAP storage (metadata version 9, ``cdr``,
``ros2msg`` schemas), as ``ros2 bag record`` does. It is written beside the target and
renamed into place only when complete, so a failed run never leaves a half-written bag.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
import contextlib
from dataclasses import dataclass
import os
from pathlib import Path
import shutil

from rosbags.highlevel import AnyReader
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore


class BagError(RuntimeError):
    """A bag that cannot be read (missing, not a ROS 2 bag, corrupt)."""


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


def _normalise_type(name: str) -> str:
    """'sensor_msgs/Image' (older bags) → 'sensor_msgs/msg/Image'."""
    parts = name.split('/')
    return f'{parts[0]}/msg/{parts[1]}' if len(parts) == 2 else name


def _normalise_topic(name: str) -> str:
    return name if name.startswith('/') else '/' + name


class BagReader:
    """Iterate the raw messages of one bag, whatever its layout (see the module doc)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f'{self.path}: no such bag')
        if self.path.is_dir() and (self.path / 'metadata.yaml').is_file():
            self._kind = 'rosbag2'
        elif self.path.is_file() and self.path.suffix == '.mcap':
            self._kind = 'mcap'
            self._files = [self.path]
        elif self.path.is_dir() and sorted(self.path.glob('*.mcap')):
            self._kind = 'mcap'
            self._files = sorted(self.path.glob('*.mcap'))
        else:
            raise BagError(f'{self.path}: not a rosbag2 directory or an .mcap file')
        self.warnings: list[str] = []
        try:
            self.topics = self._topics()
        except BagError as error:
            mcap_files = sorted(self.path.glob('*.mcap')) if self.path.is_dir() else []
            if self._kind != 'rosbag2' or not mcap_files:
                raise
            # A recording cut short (no summary, no end magic) still has its first messages:
            # read its MCAP files front to back instead.
            self.warnings.append(f'{error}; reading the MCAP files without their index')
            self._kind, self._files = 'mcap', mcap_files
            self.topics = self._topics()

    def _topics(self) -> list[TopicInfo]:
        try:
            if self._kind == 'rosbag2':
                with AnyReader([self.path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) \
                        as reader:
                    counts: dict[tuple[str, str], int] = {}
                    for connection in reader.connections:
                        key = (_normalise_topic(connection.topic),
                               _normalise_type(connection.msgtype))
                        counts[key] = counts.get(key, 0) + connection.msgcount
                    return [TopicInfo(t, m, c) for (t, m), c in counts.items()]
            return self._mcap_topics()
        except BagError:
            raise
        except Exception as error:  # any reader failure means a bad bag
            raise BagError(f'{self.path}: cannot read: {error}') from error

    def _mcap_topics(self) -> list[TopicInfo]:
        from mcap.reader import make_reader

        counts: dict[tuple[str, str], int] = {}

        def count(schema, channel, number: int) -> None:
            key = (_normalise_topic(channel.topic), _normalise_type(schema.name if schema else ''))
            counts[key] = counts.get(key, 0) + number

        for file in self._files:
            with open(file, 'rb') as stream:
                try:
                    summary = make_reader(stream).get_summary()
                except Exception:  # a truncated file has no readable summary
                    summary = None
                if summary is not None and summary.statistics is not None:
                    for channel_id, channel in summary.channels.items():
                        count(summary.schemas.get(channel.schema_id), channel,
                              summary.statistics.channel_message_counts.get(channel_id, 0))
                    continue
            for schema, channel, _ in self._stream_file(file):  # no summary: scan
                count(schema, channel, 1)
        return [TopicInfo(t, m, c) for (t, m), c in counts.items()]

    def _stream_file(self, file: Path):
        """Messages of one MCAP file front to back, stopping quietly where it is cut off."""
        from mcap.reader import NonSeekingReader

        with open(file, 'rb') as stream:
            messages = NonSeekingReader(stream).iter_messages(log_time_order=False)
            while True:
                try:
                    yield next(messages)
                except StopIteration:
                    return
                except Exception as error:  # the rest of the file is unreadable
                    self.warnings.append(f'{file.name}: cut off: {error}')
                    return

    def messages(self, topics: Sequence[str]) -> Iterator[RawMessage]:
        """The messages of ``topics``: in log-time order from a rosbag2 directory, in file
        order from bare MCAP files (as they were recorded).

        A file cut off part-way ends early with a note in :attr:`warnings`; a bag that turns
        out corrupt raises BagError, after the messages before that have been yielded.
        """
        wanted = {_normalise_topic(t) for t in topics}
        count = 0
        try:
            if self._kind == 'rosbag2':
                with AnyReader([self.path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) \
                        as reader:
                    connections = [c for c in reader.connections
                                   if _normalise_topic(c.topic) in wanted]
                    for connection, timestamp, data in reader.messages(connections=connections):
                        count += 1
                        yield RawMessage(_normalise_topic(connection.topic),
                                         _normalise_type(connection.msgtype), timestamp,
                                         bytes(data))
                return
            for file in self._files:
                for schema, channel, message in self._stream_file(file):
                    topic = _normalise_topic(channel.topic)
                    if topic in wanted:
                        count += 1
                        yield RawMessage(topic, _normalise_type(schema.name if schema else ''),
                                         message.log_time, bytes(message.data))
        except Exception as error:  # the reader libraries raise many kinds
            raise BagError(f'{self.path}: unreadable after {count} messages: {error}') from error


def _reliable_qos(depth: int = 10) -> Qos:
    zero = QosTime(sec=0, nsec=0)
    return Qos(
        history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
        durability=QosDurability.VOLATILE, deadline=zero, lifespan=zero,
        liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
        avoid_ros_namespace_conventions=False,
    )


class BagWriter:
    """A rosbag2 MCAP directory written atomically: use as a context manager.

    On a clean exit the bag is renamed to ``path``; on an exception it is deleted and
    ``path`` is left untouched.
    """

    def __init__(self, path: str | Path, overwrite: bool = False) -> None:
        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise BagError(f'{self.path} exists already (use --overwrite to replace it)')
        # Written as <parent>/.<name>.partial-<pid>/<name>, so that the storage file inside
        # is already called <name>_0.mcap, then moved into place.
        self._scratch = self.path.with_name(f'.{self.path.name}.partial-{os.getpid()}')
        self._partial = self._scratch / self.path.name
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}

    def __enter__(self) -> BagWriter:
        shutil.rmtree(self._scratch, ignore_errors=True)
        self._scratch.mkdir(parents=True)
        self._writer = Writer(self._partial, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        return self

    def write(self, topic: str, msgtype: str, log_time_ns: int, data: bytes) -> None:
        connection = self._connections.get(topic)
        if connection is None:
            connection = self._writer.add_connection(
                topic, msgtype, typestore=self._typestore, offered_qos_profiles=[_reliable_qos()]
            )
            self._connections[topic] = connection
            self.counts[topic] = 0
        self._writer.write(connection, log_time_ns, data)
        self.counts[topic] += 1

    def __exit__(self, kind, error, traceback) -> None:
        try:
            if kind is None:
                self._writer.close()
                if self.path.exists():
                    shutil.rmtree(self.path)
                self._partial.rename(self.path)
            else:
                with contextlib.suppress(Exception):
                    self._writer.close()
        finally:
            shutil.rmtree(self._scratch, ignore_errors=True)
