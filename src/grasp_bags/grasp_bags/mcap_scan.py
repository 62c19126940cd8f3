"""An MCAP file read front to back as far as it goes, for files that did not end well (no ROS).

A recorder that is killed leaves its MCAP file without the summary section and footer; a
file that is cut off (a full disk, a copy interrupted, a recorder killed while writing)
also ends inside a record, usually a chunk. mcap's own readers stop at the first record
they cannot read whole, so every message of that last chunk is lost with it. Chunks are
compressed as one lz4 frame or zstd frame each (or not at all), and both decompress from
the front: :class:`McapScan` decompresses what there is of a cut-off chunk and keeps each
message in it that is complete, then stops there. Everything else follows the MCAP
specification: records are ``opcode (u8), length (u64), body``; schemas and channels may
be inside chunks (the mcap writer puts them there) or outside.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Generator, Iterator
from dataclasses import dataclass, field
import io
from pathlib import Path
import struct
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

MAGIC = b'\x89MCAP0\r\n'
_RECORD_HEAD = struct.Struct('<BQ')
_MESSAGE_HEAD = struct.Struct('<HIQQ')  # channel id, sequence, log time, publish time
# Chunk body up to its records: start and end time, uncompressed size, CRC, then the
# compression as a length-prefixed string and the length of the records.
_CHUNK_TIMES = struct.Struct('<QQQI')


class NotMcapError(ValueError):
    """The file does not start with the MCAP magic."""


@dataclass
class ScanEnd:
    """How a file ended: ``complete`` (footer and closing magic read), or where it stops."""

    complete: bool = False
    offset: int = 0          # where the unreadable part starts (the file size if none)
    reason: str = ''         # '' for a clean end; why the rest could not be read
    salvaged: int = 0        # messages kept from a chunk that is cut off or damaged

    @property
    def cut(self) -> bool:
        """Whether data was lost: the file ends inside a record, or a record is unreadable."""
        return bool(self.reason)


@dataclass
class McapScan:
    """Iterate :meth:`messages` once; the attributes describe what was found on the way.

    ``schemas`` and ``channels`` by id; ``compressions`` counts chunks by compression
    (``''`` uncompressed); ``largest_chunk`` is the largest uncompressed chunk in bytes;
    ``metadata`` and ``attachments`` are the records of those kinds outside chunks;
    ``end`` says how the file ended once :meth:`messages` is exhausted.
    """

    path: Path
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    compressions: Counter[str] = field(default_factory=Counter)
    largest_chunk: int = 0
    metadata: list[Metadata] = field(default_factory=list)
    attachments: list[Attachment] = field(default_factory=list)
    end: ScanEnd = field(default_factory=ScanEnd)
    _inner_whole: bool = field(default=False, repr=False)  # the last chunk's records all read

    def messages(self) -> Generator[tuple[Schema | None, Channel, Message], None, None]:
        """Every complete message with its channel and schema, in file order."""
        with open(self.path, 'rb') as stream:
            if stream.read(len(MAGIC)) != MAGIC:
                raise NotMcapError(f'{self.path}: not an MCAP file (no MCAP magic at its start)')
            yield from self._records(stream)

    # -- the data and summary sections ---------------------------------------------------

    def _records(self, stream: BinaryIO) -> Iterator[tuple[Schema | None, Channel, Message]]:
        offset = len(MAGIC)
        while True:
            head = stream.read(_RECORD_HEAD.size)
            if not head:
                self.end = ScanEnd(offset=offset)  # ends between records: nothing lost
                return
            if len(head) < _RECORD_HEAD.size:
                self.end = ScanEnd(offset=offset, reason='cut off inside a record header')
                return
            opcode, length = _RECORD_HEAD.unpack(head)
            body = stream.read(length)
            if len(body) < length:
                name = _name(opcode)
                if opcode == Opcode.CHUNK:
                    found = list(self._partial_chunk(body))
                    yield from found
                    self.end = ScanEnd(offset=offset, salvaged=len(found), reason=(
                        f'cut off inside a chunk ({len(body)} of its {length} bytes); '
                        f'{len(found)} complete messages kept from it'))
                else:
                    self.end = ScanEnd(offset=offset, reason=(
                        f'cut off inside a {name} record ({len(body)} of {length} bytes)'))
                return
            if opcode == Opcode.FOOTER:
                complete = stream.read(len(MAGIC)) == MAGIC
                self.end = ScanEnd(complete=complete, offset=offset, reason='' if complete
                                   else 'cut off after the footer (no closing magic)')
                return
            try:
                yield from self._record(opcode, body)
            except _DamagedChunkError as error:
                self.end = ScanEnd(offset=offset, salvaged=error.salvaged, reason=str(error))
                return
            except Exception as error:  # a record whose fields do not parse
                self.end = ScanEnd(offset=offset, reason=(
                    f'unreadable {_name(opcode)} record: {error or type(error).__name__}'))
                return
            offset += _RECORD_HEAD.size + length

    def _record(self, opcode: int, body: bytes) -> Iterator[tuple[Schema | None, Channel,
                                                                 Message]]:
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.HEADER:
            self.header = Header.read(stream)
        elif opcode == Opcode.CHUNK:
            yield from self._chunk(body)
        elif opcode == Opcode.METADATA:
            self.metadata.append(Metadata.read(stream))
        elif opcode == Opcode.ATTACHMENT:
            self.attachments.append(Attachment.read(stream))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
            yield from self._inner(opcode, body)
        # indexes, statistics, summary offsets, data end: nothing the messages need

    # -- chunks -----------------------------------------------------------------------------

    def _chunk_head(self, body: bytes) -> tuple[int, str, int] | None:
        """(uncompressed size, compression, offset of the records) or None if cut short."""
        if len(body) < _CHUNK_TIMES.size + 4:
            return None
        uncompressed = _CHUNK_TIMES.unpack_from(body)[2]
        at = _CHUNK_TIMES.size
        (name_length,) = struct.unpack_from('<I', body, at)
        at += 4
        if len(body) < at + name_length + 8:
            return None
        compression = body[at:at + name_length].decode('utf-8', 'replace')
        return uncompressed, compression, at + name_length + 8

    def _chunk(self, body: bytes) -> Iterator[tuple[Schema | None, Channel, Message]]:
        head = self._chunk_head(body)
        if head is None:
            raise ValueError('chunk header too short')
        uncompressed, compression, start = head
        self.compressions[compression] += 1
        self.largest_chunk = max(self.largest_chunk, uncompressed)
        try:  # the usual case, as fast as mcap's own reader: a chunk that reads whole
            records = breakup_chunk(Chunk.read(ReadDataStream(io.BytesIO(body))))
        except Exception:  # damaged: keep what decompresses and parses before the damage
            records = None
        if records is not None:
            for record in records:
                if isinstance(record, Schema):
                    self.schemas[record.id] = record
                elif isinstance(record, Channel):
                    self.channels[record.id] = record
                elif isinstance(record, Message):
                    yield self._known(record)
            return
        data, error = _decompress(compression, memoryview(body)[start:], whole=True)
        found = 0
        for item in self._inner_records(data):
            found += 1
            yield item
        if error is None and self._inner_whole:
            return  # mcap's reader refused it, but every record in it reads
        raise _DamagedChunkError(
            f'a chunk does not read whole ({compression or "uncompressed"}: '
            f'{error or "a record inside is cut short"}); {found} complete messages kept '
            'from it', found)

    def _known(self, message: Message) -> tuple[Schema | None, Channel, Message]:
        """A message with its channel and schema (the channel must be defined before)."""
        channel = self.channels.get(message.channel_id)
        if channel is None:
            raise ValueError(f'a message of channel {message.channel_id}, which the file '
                             'has not defined before')
        return self.schemas.get(channel.schema_id), channel, message

    def _partial_chunk(self, body: bytes) -> Iterator[tuple[Schema | None, Channel, Message]]:
        head = self._chunk_head(body)
        if head is None:
            return
        uncompressed, compression, start = head
        self.compressions[compression] += 1
        self.largest_chunk = max(self.largest_chunk, uncompressed)
        data, _ = _decompress(compression, memoryview(body)[start:], whole=False)
        yield from self._inner_records(data)

    def _inner_records(self, data: bytes | memoryview
                       ) -> Iterator[tuple[Schema | None, Channel, Message]]:
        """The records of a chunk's data; a record cut short ends it."""
        view = memoryview(data)
        at = 0
        self._inner_whole = False
        while at + _RECORD_HEAD.size <= len(view):
            opcode, length = _RECORD_HEAD.unpack_from(view, at)
            body_at = at + _RECORD_HEAD.size
            if body_at + length > len(view):
                return
            if opcode == Opcode.MESSAGE:  # the hot path: one copy, of the message's data
                yield self._message(view, body_at, length)
            else:
                yield from self._inner(opcode, bytes(view[body_at:body_at + length]))
            at = body_at + length
        self._inner_whole = at == len(view)

    def _message(self, view: memoryview, at: int, length: int
                 ) -> tuple[Schema | None, Channel, Message]:
        if length < _MESSAGE_HEAD.size:
            raise ValueError(f'a message record of {length} bytes')
        channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(view, at)
        return self._known(Message(channel_id=channel_id, log_time=log_time,
                                   publish_time=publish_time, sequence=sequence,
                                   data=bytes(view[at + _MESSAGE_HEAD.size:at + length])))

    def _inner(self, opcode: int, body: bytes) -> Iterator[tuple[Schema | None, Channel,
                                                                Message]]:
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.SCHEMA:
            schema = Schema.read(stream)
            self.schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = Channel.read(stream)
            self.channels[channel.id] = channel
        elif opcode == Opcode.MESSAGE:
            yield self._message(memoryview(body), 0, len(body))


class _DamagedChunkError(Exception):
    def __init__(self, text: str, salvaged: int) -> None:
        super().__init__(text)
        self.salvaged = salvaged


def _decompress(compression: str, data: bytes | memoryview, whole: bool
                ) -> tuple[bytes, str | None]:
    """As much of a chunk's records as decompresses, and why not all of it (None if all).

    Fed in pieces, so that damage part-way keeps what decompressed before it."""
    if compression == '':
        return bytes(data), None
    if compression == 'zstd':
        import zstandard

        decompressor = zstandard.ZstdDecompressor().decompressobj()
    elif compression == 'lz4':
        import lz4.frame

        decompressor = lz4.frame.LZ4FrameDecompressor()
    else:
        return b'', f'unknown compression {compression!r}'
    out = bytearray()
    try:
        for at in range(0, len(data), _PIECE):
            out += decompressor.decompress(data[at:at + _PIECE])
            if decompressor.eof:
                break
    except Exception as error:  # the compressed data itself is damaged
        return bytes(out), f'{type(error).__name__}: {error}'
    if whole and not decompressor.eof:
        return bytes(out), 'the frame ends early'
    return bytes(out), None


_PIECE = 1 << 16


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower().replace('_', ' ')
    except ValueError:
        return f'unknown (opcode 0x{opcode:02x})'
