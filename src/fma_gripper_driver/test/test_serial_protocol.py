"""The serial codec against hand-written frames (checksums worked out by hand)."""

from __future__ import annotations

import pytest

from fma_gripper_driver.protocol.serial import (
    MAX_LINE_BYTES,
    Ack,
    ChecksumError,
    FormatError,
    InfoReply,
    InfoRequest,
    LineFramer,
    Nak,
    NakCode,
    Ping,
    RangeError,
    SetPoints,
    Status,
    Vent,
    checksum,
    decode_board_line,
    decode_host_line,
    encode,
    frame,
    next_seq,
    unframe,
)

# (message, the exact bytes on the wire)
HOST_FRAMES = [
    (
        SetPoints(7, (100000, 0, 0, 0, 50000, 0, 0, 0, 250000)),
        b'$SET,7,100000,0,0,0,50000,0,0,0,250000*46\r\n',
    ),
    (SetPoints(65535, (0,) * 9), b'$SET,65535,0,0,0,0,0,0,0,0,0*42\r\n'),
    (Vent(8), b'$VENT,8*1D\r\n'),
    (Ping(9), b'$PING,9*05\r\n'),
    (Ping(0), b'$PING,0*0C\r\n'),
    (InfoRequest(10), b'$INFO,10*23\r\n'),
]
BOARD_FRAMES = [
    (Ack(7), b'$ACK,7*52\r\n'),
    (Nak(7, NakCode.CHK), b'$NAK,7,CHK*33\r\n'),
    (Nak(7, NakCode.FMT), b'$NAK,7,FMT*2C\r\n'),
    (Nak(7, NakCode.RANGE), b'$NAK,7,RANGE*2C\r\n'),
    (InfoReply(10, 'fma-emu-1.0', 9, 250000), b'$INFO,10,fma-emu-1.0,9,250000*09\r\n'),
    (
        Status(1234, (100000, 0, 0, 0, 50000, 0, 0, 0, 250000), 0x03),
        b'$STA,1234,100000,0,0,0,50000,0,0,0,250000,03*5E\r\n',
    ),
]


def test_checksum_is_the_xor_of_the_body():
    # P^I^N^G^,^0 = 0x50^0x49^0x4E^0x47^0x2C^0x30 = 0x0C
    assert checksum('PING,0') == 0x0C
    assert checksum(b'ACK,7') == 0x52
    assert checksum('') == 0


@pytest.mark.parametrize(('message', 'wire'), HOST_FRAMES)
def test_host_messages_encode_and_decode_exactly(message, wire):
    assert encode(message) == wire
    assert decode_host_line(wire) == message


@pytest.mark.parametrize(('message', 'wire'), BOARD_FRAMES)
def test_board_messages_encode_and_decode_exactly(message, wire):
    assert encode(message) == wire
    assert decode_board_line(wire) == message


def test_every_nak_code_round_trips():
    assert {code.value for code in NakCode} == {'CHK', 'FMT', 'RANGE'}
    for code in NakCode:
        assert decode_board_line(encode(Nak(300, code))) == Nak(300, code)


def test_lower_case_checksum_and_bare_newline_are_accepted():
    assert decode_board_line(b'$ACK,7*52\n') == Ack(7)
    assert decode_host_line(b'$VENT,8*1d\r\n') == Vent(8)


def test_a_wrong_checksum_is_a_checksum_error_with_the_seq():
    with pytest.raises(ChecksumError) as caught:
        decode_host_line(b'$PING,9*06\r\n')
    assert caught.value.seq == 9
    assert caught.value.code is NakCode.CHK


@pytest.mark.parametrize(
    'line',
    [
        b'PING,9*05\r\n',  # no $
        b'$PING,9\r\n',  # no checksum
        b'$PING,9*5\r\n',  # one hex digit
        b'$PING,9*XY\r\n',  # not hex
        b'$PI\xffNG,9*05\r\n',  # not ASCII
    ],
)
def test_malformed_frames_are_format_errors(line):
    with pytest.raises(FormatError):
        unframe(line)


def _framed(body: str) -> bytes:
    return f'${body}*{checksum(body):02X}\r\n'.encode()


@pytest.mark.parametrize(
    ('body', 'error', 'seq'),
    [
        ('SET,3,1,2,3,4,5,6,7,8', FormatError, 3),  # 8 pressures
        ('SET,3,1,2,3,4,5,6,7,8,9,10', FormatError, 3),  # 10 pressures
        ('SET,3,1,2,3,4,5,6,7,8,+9', FormatError, 3),  # not plain decimal
        ('SET,3,1,2,3,4,5,6,7,8,1e3', FormatError, 3),
        ('SET,3,1,2,3,4,5,6,7,8, 9', FormatError, 3),
        ('SET,3,1,2,3,4,5,6,7,8,-1', RangeError, 3),  # negative
        ('SET,3,1,2,3,4,5,6,7,8,250001', RangeError, 3),  # above the board's max
        ('PING,65536', RangeError, None),  # seq out of range
        ('PING,x', FormatError, None),
        ('PING', FormatError, None),
        ('PING,4,5', FormatError, 4),
        ('FOO,4', FormatError, 4),
    ],
)
def test_bad_host_bodies_raise_the_error_a_board_naks_with(body, error, seq):
    with pytest.raises(error) as caught:
        decode_host_line(_framed(body), max_pa=250_000)
    assert caught.value.seq == seq


@pytest.mark.parametrize(
    'body',
    [
        'STA,1,0,0,0,0,0,0,0,0,00',  # 8 pressures
        'STA,1,0,0,0,0,0,0,0,0,0,ZZ',  # flags not hex
        'ACK',
        'NAK,1,XYZ',
        'INFO,1,fw,9',
        'HELLO,1',
    ],
)
def test_bad_board_bodies_are_rejected(body):
    with pytest.raises((FormatError, RangeError)):
        decode_board_line(_framed(body))


def test_framing_refuses_separators_and_overlong_lines():
    with pytest.raises(ValueError, match='framing character'):
        frame('PING,1*')
    longest = 'X' * (MAX_LINE_BYTES - 6)  # $ + body + *HH + CRLF = 128
    assert len(frame(longest)) == MAX_LINE_BYTES
    with pytest.raises(ValueError, match='exceeds 128'):
        frame(longest + 'X')


def test_seq_wraps_at_65536():
    assert next_seq(65535) == 0
    assert next_seq(41) == 42


# ---- the line framer -------------------------------------------------------------------------


def test_framer_splits_lines_delivered_in_pieces():
    framer = LineFramer()
    stream = b'$ACK,7*52\r\n$PING,9*05\r\n'
    lines = []
    for i in range(len(stream)):
        lines += framer.feed(stream[i : i + 1])
    assert lines == [b'$ACK,7*52', b'$PING,9*05']
    assert framer.garbage_bytes == 0


def test_framer_skips_garbage_and_resynchronises_on_dollar():
    framer = LineFramer()
    lines = framer.feed(b'\x00\xffnoise\r\n$ACK,7*52\r\nmore junk$PING,9*05\r\n')
    assert lines == [b'$ACK,7*52', b'$PING,9*05']
    assert framer.garbage_bytes == len(b'\x00\xffnoise\r\n') + len(b'more junk')


def test_framer_drops_a_line_interrupted_by_a_new_one():
    framer = LineFramer()
    assert framer.feed(b'$ACK,7*5$PING,9*05\r\n') == [b'$PING,9*05']
    assert framer.truncated_lines == 1


def test_framer_drops_overlong_lines_and_recovers():
    framer = LineFramer()
    overlong = b'$' + b'A' * 200 + b'*00\r\n'
    assert framer.feed(overlong[:100]) == []
    assert framer.feed(overlong[100:] + b'$ACK,7*52\r\n') == [b'$ACK,7*52']
    assert framer.overlong_lines == 1
    exactly_max = frame('X' * (MAX_LINE_BYTES - 6))
    assert framer.feed(exactly_max) == [exactly_max.rstrip(b'\r\n')]
