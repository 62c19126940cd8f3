"""Raw (CDR) messages from bags and into new ones, with rosbags and mcap (no ROS here).

Reading takes whatever users bring (see :class:`BagReader`): rosbag2 directories with
metadata versions 4 to 9 and MCAP or sqlite3 storage (split bags included), directories
whose ``metadata.yaml`` is missing or unusable, a bare ``.mcap`` or ``.db3`` file, MCAP
chunks compressed with zstd, lz4 or not at all, files without a summary section or cut off
part-way, legacy type names (``pkg/Type``) and topic names without a leading slash.
Messages come out as CDR bytes with their topic, type and log time, so the caller
deserialises them with whatever message classes it uses.

Writing (:class:`BagWriter`) produces a rosbag2 directory with MCAP storage, as
``ros2 bag record`` does: ``metadata.yaml`` version 9 with the offered QoS profiles,
``cdr`` channels and ``ros2msg`` schemas holding the full message definitions, so that
``ros2 bag``, Foxglove and rosbags decode it. Chunks are written as they fill (and on
:meth:`BagWriter.flush`), so a recording that is killed keeps what was flushed.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
import contextlib
from dataclasses import dataclass
import functools
import json
import os
from pathlib import Path
import re
import shutil
import sys
import tempfile

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader as Rosbag2Reader
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_typestore
import yaml

IMAGE_TYPES = ('sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage')
STORAGE_SUFFIXES = ('.mcap', '.db3')
COMPRESSIONS = ('none', 'zstd', 'lz4')
MCAP_MAGIC = b'\x89MCAP0\r\n'

# rmw's "infinite" duration (RMW_DURATION_INFINITE), as rosbag2 writes it.
INFINITE = QosTime(sec=9223372036, nsec=854775807)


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
    offered_qos: tuple[Qos, ...] = ()  # as recorded; empty when the bag does not say


def normalise_type(name: str) -> str:
    """'sensor_msgs/Image' (older bags) → 'sensor_msgs/msg/Image'."""
    parts = name.split('/')
    return f'{parts[0]}/msg/{parts[1]}' if len(parts) == 2 else name


def normalise_topic(name: str) -> str:
    return name if name.startswith('/') else '/' + name


def default_qos(msgtype: str) -> Qos:
    """What ARCHITECTURE.md publishes with: reliable, depth 5 for images, 10 otherwise."""
    return Qos(
        history=QosHistory.KEEP_LAST, depth=5 if msgtype in IMAGE_TYPES else 10,
        reliability=QosReliability.RELIABLE, durability=QosDurability.VOLATILE,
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


def _parse_qos(profiles) -> tuple[Qos, ...]:
    """Offered QoS from metadata (a list in v9, a YAML string before), () if unreadable."""
    try:
        return tuple(parse_qos(profiles or []))
    except Exception:  # a profile a newer or older rosbag2 wrote differently: not fatal
        return ()


def _natural_key(path: Path) -> list:
    """bag_2.mcap before bag_10.mcap, as rosbag2 numbers split files."""
    return [int(part) if part.isdigit() else part for part in re.split(r'(\d+)', path.name)]


def _storage_files(directory: Path) -> list[Path]:
    files = [p for p in directory.iterdir() if p.is_file() and p.suffix in STORAGE_SUFFIXES]
    return sorted(files, key=_natural_key)


def _is_ros2_channel(schema, channel) -> bool:
    return channel.message_encoding == 'cdr' and schema is not None and bool(schema.name)


class BagReader:
    """Iterate the raw messages of one bag, whatever its layout (see the module doc).

    :attr:`topics` lists the ROS 2 topics with their types, counts and offered QoS.
    :attr:`warnings` says where the data ends early (a file cut off part-way): what was
    read is all there is. :attr:`notes` says what was tolerated without losing data (a
    missing or unusable ``metadata.yaml``, channels that are not ROS 2 CDR, skipped);
    :attr:`skipped` counts the messages of such channels by topic. A bag that cannot be
    read at all raises :class:`BagError`.

    ``metadata.yaml`` is read here rather than by rosbags' directory reader, which yields
    nothing for a topic whose QoS in the metadata differs from the one in the storage file
    (as after editing or converting a bag); the storage files are read one by one.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.warnings: list[str] = []
        self.notes: list[str] = []
        self.skipped: dict[str, int] = {}
        self._message_compression = ''
        self._temporary: tempfile.TemporaryDirectory | None = None
        if not self.path.exists():
            raise BagError(f'{self.path}: no such bag')
        if self.path.is_dir() and (self.path / 'metadata.yaml').is_file():
            try:
                self.topics = self._read_metadata()
                return
            except BagError as error:
                files = _storage_files(self.path)
                if not files:
                    raise
                # Metadata this reader cannot use: the storage files still hold the messages.
                self.notes.append(f'{error}; reading {", ".join(f.name for f in files)} '
                                  'without it')
                self._files = files
        elif self.path.is_file() and self.path.suffix in STORAGE_SUFFIXES:
            self._files = [self.path]
        elif self.path.is_dir() and _storage_files(self.path):
            self._files = _storage_files(self.path)
            self.notes.append(f'{self.path}: no metadata.yaml; reading '
                              + ', '.join(f.name for f in self._files))
        else:
            raise BagError(f'{self.path}: not a rosbag2 directory, an .mcap or a .db3 file')
        self.topics = self._scan_topics()
        if not self.topics and self.skipped:
            found = ', '.join(sorted(self.skipped))
            raise BagError(f'{self.path}: not a ROS 2 bag: no CDR channels (found {found})')

    # -- topics -------------------------------------------------------------------------

    def _read_metadata(self) -> list[TopicInfo]:
        """Files and topics from ``metadata.yaml`` (versions 1 to 9)."""
        where = self.path / 'metadata.yaml'
        try:
            document = yaml.safe_load(where.read_text())
            info = document['rosbag2_bagfile_information']
            version = int(info['version'])
            if version > 9:
                raise BagError(f'{where}: version {version} is newer than this reader knows')
            storage = info['storage_identifier']
            if storage not in ('mcap', 'sqlite3'):
                raise BagError(f'{where}: storage {storage!r}: only mcap and sqlite3')
            names = [Path(str(p)).name for p in info['relative_file_paths']]
            mode = str(info.get('compression_mode') or '').lower()
            mode = '' if mode == 'none' else mode
            compression = str(info.get('compression_format') or '')
            if mode and (compression != 'zstd' or mode not in ('file', 'message')):
                raise BagError(f'{where}: compression {compression!r} by {mode!r}: '
                               'only zstd by file or message')
            topics = []
            for entry in info['topics_with_message_count']:
                topic = entry['topic_metadata']
                serialisation = topic.get('serialization_format', 'cdr')
                if serialisation != 'cdr':
                    self.notes.append(f'{where}: skipped {topic["name"]} ({serialisation}): '
                                      'not CDR')
                    self.skipped[normalise_topic(topic['name'])] = int(entry['message_count'])
                    continue
                topics.append(TopicInfo(normalise_topic(topic['name']),
                                        normalise_type(topic['type']),
                                        int(entry['message_count']),
                                        _parse_qos(topic.get('offered_qos_profiles'))))
        except BagError:
            raise
        except OSError as error:
            raise BagError(f'{where}: cannot read: {error}') from None
        except yaml.YAMLError as error:
            raise BagError(f'{where}: not YAML: {error}') from None
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            raise BagError(f'{where}: not rosbag2 metadata ({type(error).__name__}: '
                           f'{error})') from None
        files = [self.path / name for name in names]
        missing = [f.name for f in files if not f.is_file()]
        if missing:
            raise BagError(f'{where}: files missing: {", ".join(missing)}')
        if mode == 'file':
            files = self._decompress_files(files)
        self._message_compression = 'zstd' if mode == 'message' else ''
        self._files = files
        return _merge(topics)

    def _decompress_files(self, files: list[Path]) -> list[Path]:
        """Bags recorded with ``--compression-mode file``: each file is one zstd stream."""
        import zstandard

        self._temporary = tempfile.TemporaryDirectory(prefix='bag_io-')
        plain = []
        for file in files:
            target = Path(self._temporary.name) / file.name.removesuffix('.zstd')
            try:
                with open(file, 'rb') as source, open(target, 'wb') as sink:
                    zstandard.ZstdDecompressor().copy_stream(source, sink)
            except (OSError, zstandard.ZstdError) as error:
                raise BagError(f'{file}: cannot decompress: {error}') from None
            plain.append(target)
        return plain

    def _scan_topics(self) -> list[TopicInfo]:
        topics: list[TopicInfo] = []
        for file in self._files:
            try:
                if file.suffix == '.db3':
                    with Rosbag2Reader(file) as reader:
                        for c in reader.connections:
                            qos = tuple(getattr(c.ext, 'offered_qos_profiles', None) or ())
                            topics.append(TopicInfo(normalise_topic(c.topic),
                                                    normalise_type(c.msgtype), c.msgcount, qos))
                else:
                    topics += self._mcap_topics(file)
            except BagError:
                raise
            except Exception as error:  # any reader failure means a bad file
                raise BagError(f'{file}: cannot read: {error}') from error
        return _merge(topics)

    def _mcap_topics(self, file: Path) -> list[TopicInfo]:
        from mcap.reader import make_reader

        counts: dict[tuple[str, str], list] = {}
        skipped: dict[str, str] = {}

        def count(schema, channel, number: int) -> None:
            topic = normalise_topic(channel.topic)
            if _is_ros2_channel(schema, channel):
                entry = counts.setdefault((topic, normalise_type(schema.name)), [0, ()])
                entry[0] += number
                entry[1] = entry[1] or _parse_qos(channel.metadata.get('offered_qos_profiles'))
                return
            self.skipped[topic] = self.skipped.get(topic, 0) + number
            kind = schema.encoding if schema is not None and schema.encoding else 'no schema'
            skipped[topic] = f'{channel.message_encoding or "no encoding"}, {kind}'

        summary = None
        with open(file, 'rb') as stream:
            if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise BagError(f'{file}: not an MCAP file (no MCAP magic at its start)')
            stream.seek(0)
            with contextlib.suppress(Exception):  # a truncated file has no readable summary
                summary = make_reader(stream).get_summary()
        if summary is not None and summary.statistics is not None and summary.channels:
            for channel_id, channel in summary.channels.items():
                count(summary.schemas.get(channel.schema_id), channel,
                      summary.statistics.channel_message_counts.get(channel_id, 0))
        else:
            for schema, channel, _ in self._stream_file(file):  # no summary: scan
                count(schema, channel, 1)
        for topic, kind in skipped.items():
            self.notes.append(f'{file.name}: skipped {self.skipped[topic]} messages of '
                              f'{topic} ({kind}): not a ROS 2 CDR channel')
        return [TopicInfo(t, m, c, q) for (t, m), (c, q) in counts.items()]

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
                    note = f'{file.name}: cut off: {error or type(error).__name__}'
                    if note not in self.warnings:
                        self.warnings.append(note)
                    return

    # -- messages -----------------------------------------------------------------------

    def messages(self, topics: Sequence[str] | None = None) -> Iterator[RawMessage]:
        """The messages of ``topics`` (all ROS 2 topics when None), file after file in the
        order they were recorded (rosbag2 writes them in log-time order).

        A file cut off part-way ends early with a note in :attr:`warnings`; a bag that turns
        out corrupt raises BagError, after the messages before that have been yielded.
        """
        known = {t.topic for t in self.topics}
        wanted = {normalise_topic(t) for t in topics} & known if topics is not None else known
        if not wanted:
            return
        count = 0
        decompress = None
        if self._message_compression:
            import zstandard

            decompress = zstandard.ZstdDecompressor().decompressobj
        try:
            for file in self._files:
                source = self._db3_messages(file, wanted) if file.suffix == '.db3' \
                    else self._mcap_messages(file, wanted)
                for message in source:
                    if decompress is not None:
                        message = RawMessage(message.topic, message.msgtype,
                                             message.log_time_ns,
                                             decompress().decompress(message.data))
                    count += 1
                    yield message
        except Exception as error:  # the reader libraries raise many kinds
            raise BagError(f'{self.path}: unreadable after {count} messages: {error}') from error

    @staticmethod
    def _db3_messages(path: Path, wanted: set[str]) -> Iterator[RawMessage]:
        with Rosbag2Reader(path) as reader:
            connections = [c for c in reader.connections
                           if normalise_topic(c.topic) in wanted]
            if not connections:
                return
            for connection, timestamp, data in reader.messages(connections=connections):
                yield RawMessage(normalise_topic(connection.topic),
                                 normalise_type(connection.msgtype), timestamp, bytes(data))

    def _mcap_messages(self, file: Path, wanted: set[str]) -> Iterator[RawMessage]:
        for schema, channel, message in self._stream_file(file):
            topic = normalise_topic(channel.topic)
            if topic in wanted and _is_ros2_channel(schema, channel):
                yield RawMessage(topic, normalise_type(schema.name), message.log_time,
                                 bytes(message.data))


def _merge(topics: Iterable[TopicInfo]) -> list[TopicInfo]:
    """One entry per (topic, type): counts of split files added, the first QoS kept."""
    merged: dict[tuple[str, str], TopicInfo] = {}
    for info in topics:
        key = (info.topic, info.msgtype)
        if key in merged:
            old = merged[key]
            info = TopicInfo(old.topic, old.msgtype, old.count + info.count,
                             old.offered_qos or info.offered_qos)
        merged[key] = info
    return list(merged.values())


# -- message definitions ------------------------------------------------------------------

_DELIMITER = '=' * 80 + '\n'
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring', 'time', 'duration'}


def _share_directories() -> list[Path]:
    """Where installed interfaces keep their .msg files: the ament prefixes, then the
    Python environment (the PyPI wheels of ROS install them under ``sys.prefix/share``)."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [Path(p) / 'share' for p in dict.fromkeys(prefixes)]


def _interface_file(msgtype: str, suffix: str) -> Path | None:
    parts = normalise_type(msgtype).split('/')
    if len(parts) != 3:
        return None
    for share in _share_directories():
        candidate = share / parts[0] / parts[1] / f'{parts[2]}{suffix}'
        if candidate.is_file():
            return candidate
    return None


def _local_definition(msgtype: str) -> str | None:
    """The full text rosbag2 stores: the .msg file, then each dependency after a delimiter
    ``MSG: pkg/Type`` (recursively, each once), from the installed .msg files."""
    seen: set[str] = set()

    def text_of(name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(name)
        path = _interface_file(name, '.msg')
        if path is None:
            raise FileNotFoundError(name)
        text = path.read_text()
        package = name.split('/')[0]
        dependencies = set()
        for match in _FIELD_TYPE.finditer(text):
            field_type = match.group(1)
            if field_type in _PRIMITIVES:
                continue
            dependencies.add(field_type if '/' in field_type else f'{package}/{field_type}')
        for dependency in sorted(dependencies):
            if dependency not in seen:
                seen.add(dependency)
                text += '\n' + _DELIMITER + f'MSG: {dependency}\n' + text_of(dependency,
                                                                               depth - 1)
        return text

    try:
        return text_of(msgtype, 50)
    except (OSError, RecursionError, UnicodeDecodeError):
        return None


@functools.lru_cache(maxsize=1)
def _typestore():
    return get_typestore(Stores.ROS2_JAZZY)


@functools.lru_cache(maxsize=256)
def message_definition(msgtype: str) -> tuple[str, str]:
    """(schema encoding, text) for an MCAP schema: ``ros2msg`` and the full definition from
    the installed .msg files, else from rosbags' Jazzy type store, else ('', '')."""
    msgtype = normalise_type(msgtype)
    text = _local_definition(msgtype)
    if text is not None:
        return 'ros2msg', text
    with contextlib.suppress(Exception):
        return 'ros2msg', _typestore().generate_msgdef(msgtype, ros_version=2)[0]
    return '', ''


@functools.lru_cache(maxsize=256)
def type_hash(msgtype: str) -> str:
    """RIHS01 type hash (``type_description_hash`` of metadata v9), '' when unknown."""
    msgtype = normalise_type(msgtype)
    path = _interface_file(msgtype, '.json')
    if path is not None:
        with contextlib.suppress(OSError, ValueError, KeyError, IndexError, TypeError):
            hashes = json.loads(path.read_text())['type_hashes']
            return next(h['hash_string'] for h in hashes if h['type_name'] == msgtype)
    with contextlib.suppress(Exception):
        return _typestore().hash_rihs01(msgtype)
    return ''


# -- writing ------------------------------------------------------------------------------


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
        self.writer.start(profile='ros2', library='grasp_vision_snakes.bag_io')
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.count = 0
        self.start = self.end = None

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
                    'offered_qos_profiles': [qos_to_dict(q) for q in t.offered_qos],
                    'type_description_hash': type_hash(t.msgtype),
                 }, 'message_count': t.count}
                for t in self._topics.values()
            ],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [f.path.name for f in files],
            'files': [
                {'path': f.path.name,
                 'starting_time': {'nanoseconds_since_epoch': f.start or 0},
                 'duration': {'nanoseconds': (f.end - f.start) if f.count else 0},
                 'message_count': f.count}
                for f in files
            ],
            'custom_data': {},
            'ros_distro': 'jazzy',
        }}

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
