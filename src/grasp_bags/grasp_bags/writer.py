"""Raw (CDR) messages into a new rosbag2 bag, as ``ros2 bag record`` writes it (no ROS here).

:class:`BagWriter` produces a rosbag2 directory with MCAP storage: ``metadata.yaml`` version
9 with the offered QoS profiles, ``cdr`` channels and ``ros2msg`` schemas holding the full
message definitions, so that ``ros2 bag``, Foxglove and rosbags decode it. Chunks are written
as they fill (and on :meth:`BagWriter.flush`), so a recording that is killed keeps what was
flushed.

Built on the ``mcap`` library rather than ``rosbags.rosbag2.Writer``, which suffices for
reading but not for the recorder: it compresses MCAP chunks with zstd only (the recorder
uses lz4, several times cheaper per frame), cannot flush a chunk before it closes the bag
(a killed recorder would keep nothing), and does not split files by size.
"""

from __future__ import annotations

from collections.abc import Iterable
import contextlib
from dataclasses import dataclass
import os
from pathlib import Path
import shutil

from rosbags.interfaces import Qos
import yaml

from grasp_bags.definitions import message_definition, type_hash
from grasp_bags.metadata import FileEntry, TopicEntry, bag_metadata
from grasp_bags.qos import default_qos, qos_to_dict
from grasp_bags.records import BagError, normalise_topic, normalise_type

COMPRESSIONS = ('none', 'zstd', 'lz4')
# What recordings are compressed with: bag_record's default, and so the demo's and the launch
# file's. lz4 costs the recorder a third less CPU than zstd for a bag about 1.5 times larger,
# which keeps the loop at 30 Hz on a 2-core machine (tools writing result bags keep zstd).
RECORDING_COMPRESSION = 'lz4'


def _compression_type(name: str):
    from mcap.writer import CompressionType

    if name not in COMPRESSIONS:
        raise BagError(f'compression {name!r}: one of {", ".join(COMPRESSIONS)}')
    return {'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
            'lz4': CompressionType.LZ4}[name]


@dataclass
class _Topic:
    topic: str
    msgtype: str
    offered_qos: tuple[Qos, ...]
    count: int = 0


class _StorageFile:
    """One MCAP file of a rosbag2 directory (schemas and channels registered lazily)."""

    def __init__(self, path: Path, compression: str, chunk_size: int) -> None:
        from mcap.writer import Writer

        self.path = path
        self.stream = open(path, 'xb')  # noqa: SIM115  closed in finish()
        self.writer = Writer(self.stream, chunk_size=chunk_size,
                             compression=_compression_type(compression))
        self.writer.start(profile='ros2', library='grasp_bags')
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.count = 0
        self.start: int | None = None  # log times (ns) of the first and last message
        self.end: int | None = None

    def channel(self, topic: _Topic) -> int:
        channel = self.channels.get(topic.topic)
        if channel is None:
            schema = self.schemas.get(topic.msgtype)
            if schema is None:
                encoding, text = message_definition(topic.msgtype)
                schema = self.writer.register_schema(topic.msgtype, encoding, text.encode())
                self.schemas[topic.msgtype] = schema
            qos = yaml.safe_dump([qos_to_dict(q) for q in topic.offered_qos],
                                 sort_keys=False) if topic.offered_qos else ''
            channel = self.writer.register_channel(
                topic.topic, 'cdr', schema,
                {'offered_qos_profiles': qos, 'topic_type_hash': type_hash(topic.msgtype)})
            self.channels[topic.topic] = channel
        return channel

    def write(self, topic: _Topic, log_time_ns: int, data: bytes, publish_time_ns: int) -> None:
        self.writer.add_message(self.channel(topic), log_time=log_time_ns, data=data,
                                publish_time=publish_time_ns)
        self.count += 1
        self.start = log_time_ns if self.start is None else min(self.start, log_time_ns)
        self.end = log_time_ns if self.end is None else max(self.end, log_time_ns)

    def size(self) -> int:
        return self.stream.tell()

    def flush(self) -> None:
        self.writer.flush()

    def finish(self) -> None:
        try:
            self.writer.finish()
        finally:
            self.stream.close()


class BagWriter:
    """A rosbag2 MCAP directory: use as a context manager (or call :meth:`close`).

    ``atomic=True`` (results of a tool): the bag is written beside ``path`` and renamed into
    place on a clean exit; on an exception it is deleted and ``path`` is left untouched, so a
    failed run never leaves a half-written bag. ``atomic=False`` (recordings): the bag is
    written in place and closed properly even on an exception, and :meth:`flush` puts the
    messages so far on disk, so a recorder that is killed outright leaves a directory of
    MCAP files (no ``metadata.yaml``) that :class:`BagReader` still reads.

    ``split_bytes`` > 0 starts a new storage file when one reaches that size.
    """

    def __init__(self, path: str | Path, overwrite: bool = False, *, atomic: bool = True,
                 compression: str = 'zstd', chunk_size: int = 1 << 20,
                 split_bytes: int = 0) -> None:
        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise BagError(f'{self.path} exists already (use --overwrite to replace it)')
        _compression_type(compression)
        self.atomic = atomic
        self.compression, self.chunk_size, self.split_bytes = compression, chunk_size, split_bytes
        # Written as <parent>/.<name>.partial-<pid>/<name>, so that the storage files inside
        # are already called <name>_0.mcap ..., then moved into place.
        self._scratch = self.path.with_name(f'.{self.path.name}.partial-{os.getpid()}')
        self._directory = self._scratch / self.path.name if atomic else self.path
        self._topics: dict[str, _Topic] = {}
        self._files: list[_StorageFile] = []
        self._open = False
        self.counts: dict[str, int] = {}

    def __enter__(self) -> BagWriter:
        return self.open()

    def open(self) -> BagWriter:
        if self.atomic:
            shutil.rmtree(self._scratch, ignore_errors=True)
            self._directory.mkdir(parents=True)
        else:
            if self.path.exists():
                shutil.rmtree(self.path)
            self.path.mkdir(parents=True)
        self._new_file()
        self._open = True
        return self

    def _new_file(self) -> None:
        name = f'{self.path.name}_{len(self._files)}.mcap'
        self._files.append(_StorageFile(self._directory / name, self.compression,
                                        self.chunk_size))

    def add_topic(self, topic: str, msgtype: str, offered_qos: Iterable[Qos] = ()) -> None:
        """Declare a topic (with the QoS its publishers offered) before its first message."""
        topic = normalise_topic(topic)
        if topic not in self._topics:
            msgtype = normalise_type(msgtype)
            qos = tuple(offered_qos) or (default_qos(msgtype),)
            self._topics[topic] = _Topic(topic, msgtype, qos)
            self.counts[topic] = 0

    def write(self, topic: str, msgtype: str, log_time_ns: int, data: bytes,
              publish_time_ns: int | None = None) -> None:
        topic = normalise_topic(topic)
        if topic not in self._topics:
            self.add_topic(topic, msgtype)
        entry = self._topics[topic]
        current = self._files[-1]
        current.write(entry, log_time_ns, bytes(data),
                      log_time_ns if publish_time_ns is None else publish_time_ns)
        entry.count += 1
        self.counts[topic] += 1
        if self.split_bytes and current.size() >= self.split_bytes:
            current.finish()
            self._new_file()

    def flush(self) -> None:
        """Close the chunk in progress and hand everything to the operating system."""
        if self._open:
            self._files[-1].flush()

    def metadata(self) -> dict:
        """``metadata.yaml`` (version 9) of what has been written."""
        files = [f for f in self._files if f.count or f is self._files[0]]
        return bag_metadata(
            [TopicEntry(t.topic, t.msgtype, t.offered_qos, t.count) for t in self._topics.values()],
            [FileEntry(f.path.name, f.count, f.start, f.end) for f in files])

    def close(self) -> None:
        """Finish every storage file, write ``metadata.yaml``, move the bag into place."""
        if not self._open:
            return
        self._open = False
        self._files[-1].finish()
        for extra in self._files[1:]:
            if not extra.count:  # a split that received nothing
                extra.path.unlink(missing_ok=True)
        (self._directory / 'metadata.yaml').write_text(
            yaml.safe_dump(self.metadata(), sort_keys=False))
        if self.atomic:
            try:
                if self.path.exists():
                    shutil.rmtree(self.path)
                self._directory.rename(self.path)
            finally:
                shutil.rmtree(self._scratch, ignore_errors=True)

    def abort(self) -> None:
        """Give up: an atomic bag disappears, a recording is closed as far as it got."""
        if not self.atomic:
            self.close()
            return
        if self._open:
            self._open = False
            with contextlib.suppress(Exception):
                self._files[-1].finish()
        shutil.rmtree(self._scratch, ignore_errors=True)

    def __exit__(self, kind, error, traceback) -> None:
        if kind is None:
            self.close()
        else:
            self.abort()

