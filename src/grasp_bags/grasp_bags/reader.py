"""Raw (CDR) messages out of whatever bag users bring (rosbags and mcap; no ROS here).

:class:`BagReader` reads rosbag2 directories with metadata versions 4 to 9 and MCAP or
sqlite3 storage (split bags included), directories whose ``metadata.yaml`` is missing or
unusable, a bare ``.mcap`` or ``.db3`` file, MCAP chunks compressed with zstd, lz4 or not at
all, files without a summary section or cut off part-way, legacy type names (``pkg/Type``)
and topic names without a leading slash. Messages come out as CDR bytes with their topic,
type and log time, so the caller deserialises them with whatever message classes it uses.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
import contextlib
from pathlib import Path
import re
import tempfile

from rosbags.rosbag2 import Reader as Rosbag2Reader
import yaml

from grasp_bags.mcap_scan import MAGIC, McapScan, NotMcapError
from grasp_bags.qos import recorded_qos
from grasp_bags.records import (
    STORAGE_SUFFIXES,
    BagError,
    RawMessage,
    TopicInfo,
    normalise_topic,
    normalise_type,
)


def _natural_key(path: Path) -> list:
    """bag_2.mcap before bag_10.mcap, as rosbag2 numbers split files."""
    return [int(part) if part.isdigit() else part for part in re.split(r'(\d+)', path.name)]


def storage_files(directory: Path) -> list[Path]:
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
                files = storage_files(self.path)
                if not files:
                    raise
                # Metadata this reader cannot use: the storage files still hold the messages.
                self.notes.append(f'{error}; reading {", ".join(f.name for f in files)} '
                                  'without it')
                self._files = files
        elif self.path.is_file() and self.path.suffix in STORAGE_SUFFIXES:
            self._files = [self.path]
        elif self.path.is_dir() and storage_files(self.path):
            self._files = storage_files(self.path)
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
                                        recorded_qos(topic.get('offered_qos_profiles'))))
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

        self._temporary = tempfile.TemporaryDirectory(prefix='grasp_bags-')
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
                entry[1] = entry[1] or recorded_qos(channel.metadata.get('offered_qos_profiles'))
                return
            self.skipped[topic] = self.skipped.get(topic, 0) + number
            kind = schema.encoding if schema is not None and schema.encoding else 'no schema'
            skipped[topic] = f'{channel.message_encoding or "no encoding"}, {kind}'

        summary = None
        with open(file, 'rb') as stream:
            if stream.read(len(MAGIC)) != MAGIC:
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
        """Messages of one MCAP file front to back, up to where it is cut off (the complete
        messages of a chunk cut part-way included; :mod:`grasp_bags.mcap_scan`)."""
        scan = McapScan(file)
        try:
            yield from scan.messages()
        except NotMcapError as error:
            raise BagError(str(error)) from None
        if scan.end.cut:
            note = f'{file.name}: {scan.end.reason} at byte {scan.end.offset}'
            if note not in self.warnings:
                self.warnings.append(note)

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
