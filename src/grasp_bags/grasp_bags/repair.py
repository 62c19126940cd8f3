"""Complete a recording that was never closed: ``bag_record --repair DIR`` (no ROS here).

A recorder killed outright (SIGKILL, out of memory, power) leaves MCAP files without their
summary section and no ``metadata.yaml``; a file cut off (a full disk, an interrupted copy)
also ends inside a chunk. :class:`BagReader` reads both as they are, but ``ros2 bag``,
Foxglove and indexed reading want complete files. :func:`repair_bag`

* rewrites each MCAP file that has no footer as a complete one: every message that can be
  read (those at the start of a chunk that is cut off included, :mod:`grasp_bags.mcap_scan`),
  with its channel, schema, times and sequence, chunked and compressed as the original was,
  and its metadata and attachment records;
* writes ``metadata.yaml`` (version 9) of what the files hold: counts, times, topics with
  their types and the QoS their publishers offered (from the channels' metadata).

It never destroys data: each new file is written beside the old one, synced, then moved
into place; a file that had an unreadable part is kept as ``NAME.orig`` (what is unreadable
is still in it), and so is a ``metadata.yaml`` that gets replaced. A file that is already
complete is left as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import os
from pathlib import Path

import yaml

from grasp_bags.mcap_scan import MAGIC, McapScan
from grasp_bags.metadata import FileEntry, TopicEntry, bag_metadata
from grasp_bags.qos import recorded_qos
from grasp_bags.records import BagError, normalise_topic, normalise_type
from grasp_bags.writer import COMPRESSIONS

DEFAULT_CHUNK_SIZE = 1 << 20
KEPT_SUFFIX = '.orig'


class RepairError(BagError):
    """Nothing that can be repaired at that path (the message says why); nothing changed."""


@dataclass
class FileResult:
    """What happened to one storage file."""

    name: str
    messages: int
    rewritten: bool = False
    kept_original: str = ''     # the name the original has now, when it was kept
    problem: str = ''           # how the file ended, when it did not end complete
    salvaged: int = 0           # messages kept from a chunk that was cut off or damaged
    compression: str = ''


@dataclass
class RepairResult:
    path: Path
    files: list[FileResult] = field(default_factory=list)
    metadata_written: bool = False
    metadata_kept: str = ''
    topics: list[TopicEntry] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def changed(self) -> bool:
        return self.metadata_written or any(f.rewritten for f in self.files)

    @property
    def messages(self) -> int:
        return sum(f.messages for f in self.files)


def repair_bag(path: str | Path, say: Callable[[str], None] = lambda text: None
               ) -> RepairResult:
    """Complete the bag at ``path`` (a rosbag2 directory of MCAP files, or one .mcap file).

    ``say`` gets a line per step. Raises :class:`RepairError` when there is nothing to
    repair there (no such path, no MCAP files, a file that is not MCAP, no messages at all)
    and ``OSError`` when writing fails (the file being repaired is then untouched; those
    before it are complete already).
    """
    path = Path(path)
    if not path.exists():
        raise RepairError(f'{path}: no such bag')
    if path.is_file():
        if path.suffix != '.mcap':
            raise RepairError(f'{path}: only MCAP files (.mcap) can be repaired')
        files, directory = [path], None
    else:
        from grasp_bags.reader import storage_files

        files = storage_files(path)
        others = [f.name for f in files if f.suffix != '.mcap']
        if others:
            raise RepairError(f'{path}: only MCAP storage can be repaired, not '
                              f'{", ".join(others)} (sqlite3 bags are written transactionally'
                              ' and read without metadata.yaml)')
        if not files:
            raise RepairError(f'{path}: no .mcap files: not a recording of bag_record')
        directory = path
    for file in files:  # refuse before changing anything
        if file.stat().st_size and not _starts_as_mcap(file):
            raise RepairError(f'{file}: not an MCAP file (no MCAP magic at its start)')
    if not any(_has_a_message(file) for file in files):
        raise RepairError(f'{path}: no messages in {", ".join(f.name for f in files)}: '
                          'nothing was recorded, nothing to repair')

    result = RepairResult(path)
    topics: dict[tuple[str, str], TopicEntry] = {}
    entries: list[FileEntry] = []
    for file in files:
        entry, outcome = _repair_file(file, topics, result.notes)
        result.files.append(outcome)
        entries.append(entry)
        say(_describe(outcome))
    result.topics = list(topics.values())
    if directory is not None:
        _write_metadata(directory, result, entries, say)
    return result


def _starts_as_mcap(file: Path) -> bool:
    with open(file, 'rb') as stream:
        return stream.read(len(MAGIC)) == MAGIC


def _has_a_message(file: Path) -> bool:
    if not file.stat().st_size:
        return False
    messages = McapScan(file).messages()
    try:
        return next(messages, None) is not None
    finally:
        messages.close()


# -- one storage file -------------------------------------------------------------------------


def _repair_file(file: Path, topics: dict[tuple[str, str], TopicEntry], notes: list[str]
                 ) -> tuple[FileEntry, FileResult]:
    """Count what ``file`` holds and, unless it is complete, rewrite it complete."""
    entry = FileEntry(file.name)
    if file.stat().st_size == 0:  # created, killed before the first flush
        replacement = file.with_name(f'.{file.name}.repairing')
        try:
            _write_empty(replacement)
            os.replace(replacement, file)
            _sync_directory(file.parent)
        finally:
            replacement.unlink(missing_ok=True)
        return entry, FileResult(file.name, 0, rewritten=True,
                                 problem='empty (stopped before its first flush)')
    scan = McapScan(file)
    if _ends_with_footer(file):
        if not _count_from_summary(file, topics, entry, notes):
            for schema, channel, message in scan.messages():
                _count(topics, entry, schema, channel, message.log_time, notes, file.name)
        return entry, FileResult(file.name, entry.count)
    replacement = file.with_name(f'.{file.name}.repairing')
    try:
        _rewrite(scan, replacement, topics, entry, notes)
        _fsync(replacement)
        written = _summary_count(replacement)
        if written != entry.count:  # never replace a file by a worse one
            raise OSError(f'{replacement}: holds {written} messages, not {entry.count}')
        outcome = FileResult(file.name, entry.count, rewritten=True,
                             problem=scan.end.reason or 'no summary section (never closed)',
                             salvaged=scan.end.salvaged, compression=_compression(scan))
        if scan.end.cut:  # what could not be read stays in the original
            kept = file.with_name(file.name + KEPT_SUFFIX)
            kept.unlink(missing_ok=True)
            os.link(file, kept)
            outcome.kept_original = kept.name
        os.replace(replacement, file)
        _sync_directory(file.parent)
    finally:
        replacement.unlink(missing_ok=True)
    return entry, outcome


# The footer record (opcode 0x02, length 20: summary start, summary offset start, CRC) and
# the closing magic: how a complete MCAP file ends.
_FOOTER = 1 + 8 + 20


def _ends_with_footer(file: Path) -> bool:
    size = file.stat().st_size
    if size < 2 * len(MAGIC) + _FOOTER:
        return False
    with open(file, 'rb') as stream:
        stream.seek(size - len(MAGIC) - _FOOTER)
        tail = stream.read()
    return tail[0] == 0x02 and tail[1:9] == (20).to_bytes(8, 'little') and \
        tail[-len(MAGIC):] == MAGIC


def _count_from_summary(file: Path, topics: dict[tuple[str, str], TopicEntry], entry: FileEntry,
                        notes: list[str]) -> bool:
    """Counts and times of a complete file from its statistics, without reading it all;
    False when it has none (a file written without a summary)."""
    from mcap.reader import make_reader

    try:
        with open(file, 'rb') as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # a footer but no readable summary: read the file instead
        return False
    if summary is None or summary.statistics is None or not summary.channels:
        return False
    statistics = summary.statistics
    for channel_id, channel in summary.channels.items():
        count = statistics.channel_message_counts.get(channel_id, 0)
        topic = _topic(topics, summary.schemas.get(channel.schema_id), channel, notes,
                       file.name)
        if topic is not None:
            topic.count += count
            entry.count += count
    if entry.count:
        entry.start, entry.end = statistics.message_start_time, statistics.message_end_time
    return True


def _summary_count(file: Path) -> int:
    """Messages in a complete file, by its summary (what ros2 bag and Foxglove see)."""
    from mcap.reader import make_reader

    with open(file, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    if summary is None or summary.statistics is None:
        raise OSError(f'{file}: the rewritten file has no summary')
    return summary.statistics.message_count


def _rewrite(scan: McapScan, target: Path, topics: dict[tuple[str, str], TopicEntry],
             entry: FileEntry, notes: list[str]) -> None:
    """Copy every readable record of ``scan`` into a complete MCAP file at ``target``."""
    from mcap.writer import CompressionType, Writer

    compression = {'': CompressionType.NONE, 'zstd': CompressionType.ZSTD,
                   'lz4': CompressionType.LZ4}
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    with open(target, 'wb') as stream:
        writer: Writer | None = None

        def started() -> Writer:
            nonlocal writer
            if writer is None:  # the header is read before any message
                writer = Writer(stream, chunk_size=scan.largest_chunk or DEFAULT_CHUNK_SIZE,
                                compression=compression[_compression(scan)])
                header = scan.header
                writer.start(profile=header.profile if header else 'ros2',
                             library=header.library if header else 'grasp_bags')
            return writer

        def channel_id(old: int) -> int:
            out = started()
            if old not in channels:
                channel = scan.channels[old]
                if channel.schema_id and channel.schema_id not in schemas:
                    schema = scan.schemas[channel.schema_id]
                    schemas[channel.schema_id] = out.register_schema(
                        schema.name, schema.encoding, schema.data)
                channels[old] = out.register_channel(
                    channel.topic, channel.message_encoding, schemas.get(channel.schema_id, 0),
                    dict(channel.metadata))
            return channels[old]

        for schema, channel, message in scan.messages():
            started().add_message(channel_id(channel.id), log_time=message.log_time,
                                  data=message.data, publish_time=message.publish_time,
                                  sequence=message.sequence)
            _count(topics, entry, schema, channel, message.log_time, notes, scan.path.name)
        out = started()
        for old in scan.channels:  # channels that got no message keep their topic
            channel_id(old)
        for metadata in scan.metadata:
            out.add_metadata(metadata.name, dict(metadata.metadata))
        for attachment in scan.attachments:
            out.add_attachment(attachment.log_time, attachment.create_time, attachment.name,
                               attachment.media_type, attachment.data)
        out.finish()


def _compression(scan: McapScan) -> str:
    """The chunk compression the file used most ('' when it had no chunk)."""
    if not scan.compressions:
        return ''
    name = scan.compressions.most_common(1)[0][0]
    return name if name in COMPRESSIONS else ''


def _count(topics: dict[tuple[str, str], TopicEntry], entry: FileEntry, schema, channel,
           log_time: int, notes: list[str], file: str) -> None:
    """One message read: its topic's count and the file's count and times."""
    topic = _topic(topics, schema, channel, notes, file)
    if topic is not None:
        topic.count += 1
        entry.add(log_time)


def _topic(topics: dict[tuple[str, str], TopicEntry], schema, channel, notes: list[str],
           file: str) -> TopicEntry | None:
    """The metadata entry of a channel's topic (None for a channel that is not ROS 2)."""
    if channel.message_encoding != 'cdr' or schema is None or not schema.name:
        note = f'{file}: {channel.topic} ({channel.message_encoding or "no encoding"}) is ' \
               'not a ROS 2 CDR channel: kept in the file, not in metadata.yaml'
        if note not in notes:
            notes.append(note)
        return None
    key = (normalise_topic(channel.topic), normalise_type(schema.name))
    topic = topics.get(key)
    if topic is None:
        topic = topics[key] = TopicEntry(
            key[0], key[1], recorded_qos(channel.metadata.get('offered_qos_profiles')),
            type_hash=channel.metadata.get('topic_type_hash', ''))
    return topic


def _write_empty(target: Path) -> None:
    """A complete MCAP file with nothing in it."""
    from mcap.writer import Writer

    with open(target, 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2', library='grasp_bags')
        writer.finish()
    _fsync(target)


# -- metadata.yaml ------------------------------------------------------------------------------


def _write_metadata(directory: Path, result: RepairResult, entries: list[FileEntry],
                    say: Callable[[str], None]) -> None:
    target = directory / 'metadata.yaml'
    if target.exists() and not any(f.rewritten for f in result.files):
        say('metadata.yaml: present, and every file is complete: left as it is')
        return
    document = bag_metadata(result.topics, entries)
    scratch = directory / '.metadata.yaml.repairing'
    try:
        scratch.write_text(yaml.safe_dump(document, sort_keys=False))
        _fsync(scratch)
        if target.exists():
            kept = directory / ('metadata.yaml' + KEPT_SUFFIX)
            kept.unlink(missing_ok=True)
            os.link(target, kept)
            result.metadata_kept = kept.name
        os.replace(scratch, target)
        _sync_directory(directory)
    finally:
        scratch.unlink(missing_ok=True)
    result.metadata_written = True
    info = document['rosbag2_bagfile_information']
    topics = ', '.join(f'{t.topic} {t.count}' for t in result.topics)
    say(f'metadata.yaml: written: {info["message_count"]} messages in '
        f'{info["duration"]["nanoseconds"] / 1e9:.1f} s ({topics})'
        + (f'; the old one is kept as {result.metadata_kept}' if result.metadata_kept else ''))


def _describe(outcome: FileResult) -> str:
    if not outcome.rewritten:
        return f'{outcome.name}: complete ({outcome.messages} messages): left as it is'
    text = f'{outcome.name}: {outcome.problem}; rewritten complete with {outcome.messages} ' \
           'messages'
    if outcome.compression:
        text += f' ({outcome.compression} chunks as before)'
    if outcome.salvaged:
        text += f', {outcome.salvaged} of them from the chunk that was cut off'
    if outcome.kept_original:
        text += f'; the original is kept as {outcome.kept_original}'
    return text


def _fsync(path: Path) -> None:
    """Put a written file on disk before it is moved into place."""
    with open(path, 'rb') as stream:
        os.fsync(stream.fileno())


def _sync_directory(directory: Path) -> None:
    """Make the renames durable (a crash right after must not undo them)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
