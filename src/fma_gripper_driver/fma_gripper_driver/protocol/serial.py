"""Codec of the valve board's serial protocol, version 1 (docs/architecture.md).

A line is ``$BODY*HH\\r\\n`` where ``HH`` is the XOR of the bytes of BODY in upper-case hex, at
most 128 bytes a line. Host and board share this module, so the driver and the emulator can
never disagree on the wire format. Decoding is strict (exact field counts, plain decimal
integers) and every failure is a typed :class:`ProtocolError` carrying the NAK code a board
answers with.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
import enum
import re

from grasp_common.chambers import CHAMBER_COUNT

MAX_LINE_BYTES = 128
SEQ_MODULO = 65536
BOARD_MS_MODULO = 2**32

_INTEGER = re.compile(r'-?[0-9]{1,10}')
_HEX = re.compile(r'[0-9A-Fa-f]{1,4}')
_CHECKSUM = re.compile(r'[0-9A-Fa-f]{2}')
_FIELD_TEXT = re.compile(r'[!-~]{1,32}')  # printable ASCII, no spaces
_FORBIDDEN = set('$*,\r\n')


class NakCode(enum.Enum):
    """Why a board refused a line."""

    CHK = 'CHK'  # bad checksum
    FMT = 'FMT'  # bad format
    RANGE = 'RANGE'  # value out of range


class ProtocolError(ValueError):
    """A line that cannot be decoded. ``seq`` is the request's seq when it could be read."""

    code = NakCode.FMT

    def __init__(self, message: str, seq: int | None = None) -> None:
        super().__init__(message)
        self.seq = seq


class ChecksumError(ProtocolError):
    code = NakCode.CHK


class FormatError(ProtocolError):
    code = NakCode.FMT


class RangeError(ProtocolError):
    code = NakCode.RANGE


# ---- messages ------------------------------------------------------------------------------


@dataclass(frozen=True)
class SetPoints:
    """host → board: all nine set-points, integer Pa, wire order."""

    seq: int
    pressures: tuple[int, ...]

    def body(self) -> str:
        return ','.join(['SET', str(self.seq), *(str(p) for p in self.pressures)])


@dataclass(frozen=True)
class Vent:
    """host → board: every chamber to atmosphere at once."""

    seq: int

    def body(self) -> str:
        return f'VENT,{self.seq}'


@dataclass(frozen=True)
class Ping:
    """host → board: heartbeat (feeds the board's watchdog)."""

    seq: int

    def body(self) -> str:
        return f'PING,{self.seq}'


@dataclass(frozen=True)
class InfoRequest:
    """host → board: ask for firmware, chamber count and the board's pressure limit."""

    seq: int

    def body(self) -> str:
        return f'INFO,{self.seq}'


@dataclass(frozen=True)
class Ack:
    seq: int

    def body(self) -> str:
        return f'ACK,{self.seq}'


@dataclass(frozen=True)
class Nak:
    seq: int
    code: NakCode

    def body(self) -> str:
        return f'NAK,{self.seq},{self.code.value}'


@dataclass(frozen=True)
class InfoReply:
    """board → host: the answer to :class:`InfoRequest` (it takes the place of an ACK)."""

    seq: int
    firmware: str
    chambers: int
    max_pa: int

    def body(self) -> str:
        return f'INFO,{self.seq},{self.firmware},{self.chambers},{self.max_pa}'


@dataclass(frozen=True)
class Status:
    """board → host: measured pressures (integer Pa) and flags, at least 20 Hz.

    ``flags`` holds the bits of :mod:`fma_gripper_driver.protocol.flags`.
    """

    board_ms: int
    pressures: tuple[int, ...]
    flags: int

    def body(self) -> str:
        return ','.join(
            ['STA', str(self.board_ms), *(str(p) for p in self.pressures), f'{self.flags:02X}']
        )


HostMessage = SetPoints | Vent | Ping | InfoRequest
BoardMessage = Ack | Nak | InfoReply | Status
Reply = Ack | Nak | InfoReply


# ---- framing -------------------------------------------------------------------------------


def checksum(body: str | bytes) -> int:
    """XOR of every byte of BODY."""
    data = body.encode('ascii') if isinstance(body, str) else body
    value = 0
    for byte in data:
        value ^= byte
    return value


def frame(body: str) -> bytes:
    """``$BODY*HH\\r\\n``; refuses bodies that could not be framed unambiguously."""
    if any(c in '$*\r\n' for c in body) or not body.isascii():
        raise ValueError(f'body {body!r} contains a framing character or non-ASCII text')
    line = f'${body}*{checksum(body):02X}\r\n'.encode('ascii')
    if len(line) > MAX_LINE_BYTES:
        raise ValueError(f'line of {len(line)} bytes exceeds {MAX_LINE_BYTES}')
    return line


def encode(message: HostMessage | BoardMessage) -> bytes:
    """The framed line of one message."""
    return frame(message.body())


def unframe(line: bytes) -> str:
    """BODY of one line (``$BODY*HH``, CR/LF optional); checks the checksum.

    Raises :class:`ChecksumError` (with the seq when it is readable, so a board can NAK it)
    or :class:`FormatError`.
    """
    line = line.rstrip(b'\r\n')
    if not line.startswith(b'$'):
        raise FormatError('line does not start with $')
    star = line.rfind(b'*')
    if star < 0 or len(line) - star != 3:
        raise FormatError('line does not end with *HH')
    try:
        body = line[1:star].decode('ascii')
        digits = line[star + 1 :].decode('ascii')
    except UnicodeDecodeError:
        raise FormatError('line holds non-ASCII bytes') from None
    if not _CHECKSUM.fullmatch(digits):
        raise FormatError(f'checksum {digits!r} is not two hex digits')
    received = int(digits, 16)
    expected = checksum(body)
    if received != expected:
        raise ChecksumError(
            f'checksum {received:02X} does not match {expected:02X}', seq=_peek_seq(body)
        )
    return body


def _peek_seq(body: str) -> int | None:
    """The seq of a (possibly corrupt) request, if its second field is a plausible seq."""
    fields = body.split(',')
    if len(fields) >= 2 and re.fullmatch(r'[0-9]{1,5}', fields[1]):
        seq = int(fields[1])
        if seq < SEQ_MODULO:
            return seq
    return None


class LineFramer:
    """Cuts a byte stream into lines, resynchronising on ``$`` after garbage.

    Bytes before a ``$`` are garbage; a line that has not ended within 128 bytes is dropped
    (an over-long line), and so is a line interrupted by a new ``$``. The counters say how
    much was thrown away, for diagnostics.
    """

    def __init__(self, max_line_bytes: int = MAX_LINE_BYTES) -> None:
        self.max_line_bytes = max_line_bytes
        self._buffer = bytearray()
        self._in_line = False
        self.garbage_bytes = 0
        self.overlong_lines = 0
        self.truncated_lines = 0

    def reset(self) -> None:
        self._buffer.clear()
        self._in_line = False

    def feed(self, data: bytes) -> list[bytes]:
        """Add received bytes; return the complete lines (from ``$``, without CR/LF)."""
        buffer = self._buffer
        buffer += data
        lines: list[bytes] = []
        while buffer:
            if not self._in_line:
                start = buffer.find(b'$')
                if start < 0:
                    self.garbage_bytes += len(buffer)
                    buffer.clear()
                    break
                self.garbage_bytes += start
                del buffer[:start]
                self._in_line = True
            newline = buffer.find(b'\n')
            restart = buffer.find(b'$', 1)
            if restart >= 0 and (newline < 0 or restart < newline):
                self.truncated_lines += 1
                self.garbage_bytes += restart
                del buffer[:restart]
                continue
            if newline < 0:
                if len(buffer) > self.max_line_bytes:
                    self.overlong_lines += 1
                    self.garbage_bytes += len(buffer)
                    buffer.clear()
                    self._in_line = False
                break
            line = bytes(buffer[: newline + 1])
            del buffer[: newline + 1]
            self._in_line = False
            if len(line) > self.max_line_bytes:
                self.overlong_lines += 1
                self.garbage_bytes += len(line)
                continue
            lines.append(line.rstrip(b'\r\n'))
        return lines


# ---- field parsing -------------------------------------------------------------------------


def _integer(text: str, what: str, low: int, high: int, seq: int | None = None) -> int:
    if not _INTEGER.fullmatch(text):
        raise FormatError(f'{what} {text!r} is not a decimal integer', seq=seq)
    value = int(text)
    if not low <= value <= high:
        raise RangeError(f'{what} {value} outside [{low}, {high}]', seq=seq)
    return value


def _seq(text: str) -> int:
    return _integer(text, 'seq', 0, SEQ_MODULO - 1)


def _pressures(
    fields: Iterable[str], low: int, high: int, seq: int | None
) -> tuple[int, ...]:
    return tuple(
        _integer(text, f'pressure of chamber {i + 1}', low, high, seq)
        for i, text in enumerate(fields)
    )


def _expect_fields(fields: list[str], count: int, seq: int | None = None) -> None:
    if len(fields) != count:
        raise FormatError(
            f'{fields[0]} needs {count - 1} fields, got {len(fields) - 1}', seq=seq
        )


def parse_host_body(body: str, max_pa: int = 2**31 - 1) -> HostMessage:
    """Decode what a board receives. Pressures must lie in ``[0, max_pa]`` (else RANGE)."""
    fields = body.split(',')
    kind = fields[0]
    if len(fields) < 2:
        raise FormatError(f'{kind!r} without a seq')
    seq = _seq(fields[1])
    if kind == 'SET':
        _expect_fields(fields, 2 + CHAMBER_COUNT, seq)
        return SetPoints(seq, _pressures(fields[2:], 0, max_pa, seq))
    simple: dict[str, type[Vent | Ping | InfoRequest]] = {
        'VENT': Vent, 'PING': Ping, 'INFO': InfoRequest,
    }
    if kind in simple:
        _expect_fields(fields, 2, seq)
        return simple[kind](seq)
    raise FormatError(f'unknown host message {kind!r}', seq=seq)


def parse_board_body(body: str) -> BoardMessage:
    """Decode what the host receives."""
    fields = body.split(',')
    kind = fields[0]
    if kind == 'STA':
        _expect_fields(fields, 3 + CHAMBER_COUNT)
        board_ms = _integer(fields[1], 'board_ms', 0, BOARD_MS_MODULO - 1)
        pressures = _pressures(fields[2:-1], -(2**31), 2**31 - 1, None)
        if not _HEX.fullmatch(fields[-1]):
            raise FormatError(f'flags {fields[-1]!r} are not hex')
        return Status(board_ms, pressures, int(fields[-1], 16))
    if len(fields) < 2:
        raise FormatError(f'{kind!r} without a seq')
    seq = _seq(fields[1])
    if kind == 'ACK':
        _expect_fields(fields, 2, seq)
        return Ack(seq)
    if kind == 'NAK':
        _expect_fields(fields, 3, seq)
        try:
            return Nak(seq, NakCode(fields[2]))
        except ValueError:
            raise FormatError(f'unknown NAK code {fields[2]!r}', seq=seq) from None
    if kind == 'INFO':
        _expect_fields(fields, 5, seq)
        if not is_valid_field_text(fields[2]):
            raise FormatError(f'firmware {fields[2]!r} is not printable text', seq=seq)
        chambers = _integer(fields[3], 'chambers', 0, 255, seq)
        max_pa = _integer(fields[4], 'max_pa', 0, 2**31 - 1, seq)
        return InfoReply(seq, fields[2], chambers, max_pa)
    raise FormatError(f'unknown board message {kind!r}')


def decode_host_line(line: bytes, max_pa: int = 2**31 - 1) -> HostMessage:
    """A framed line as a board reads it."""
    return parse_host_body(unframe(line), max_pa)


def decode_board_line(line: bytes) -> BoardMessage:
    """A framed line as the host reads it."""
    return parse_board_body(unframe(line))


def next_seq(seq: int) -> int:
    """seq counts 0..65535 and wraps."""
    return (seq + 1) % SEQ_MODULO


def is_valid_field_text(text: str) -> bool:
    """Whether ``text`` can be a field (firmware names): printable, no separators."""
    return bool(_FIELD_TEXT.fullmatch(text)) and not (set(text) & _FORBIDDEN)
