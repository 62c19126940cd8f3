"""The emulator's protocol front-ends, fed hand-written lines and frames (pure, stepped time)."""

from __future__ import annotations

import contextlib

import numpy as np

from fma_gripper_driver.emulator.board_model import BoardConfig, BoardCore
from fma_gripper_driver.emulator.fake_board import (
    CanBoardEmulator,
    Misbehaviour,
    SerialBoardEmulator,
)
from fma_gripper_driver.protocol.can import (
    CanFrame,
    StateFrame,
    decode_board_frame,
    encode_host_heartbeat,
    encode_setpoints,
    encode_vent,
)
from fma_gripper_driver.protocol.flags import FLAG_WATCHDOG_VENTED
from fma_gripper_driver.protocol.serial import (
    Ack,
    ChecksumError,
    LineFramer,
    SetPoints,
    Status,
    decode_board_line,
)


def _serial(misbehaviour: Misbehaviour | None = None) -> SerialBoardEmulator:
    return SerialBoardEmulator(BoardCore(BoardConfig(), 0.0), misbehaviour, seed=1)


def test_set_is_acknowledged_and_applied():
    emulator = _serial()
    reply = emulator.receive(b'$SET,7,100000,0,0,0,50000,0,0,0,250000*46\r\n', 0.01)
    assert reply == b'$ACK,7*52\r\n'
    assert emulator.core.setpoints.tolist() == [100000, 0, 0, 0, 50000, 0, 0, 0, 250000]
    assert emulator.received[-1] == SetPoints(7, (100000, 0, 0, 0, 50000, 0, 0, 0, 250000))


def test_info_ping_and_vent_replies():
    emulator = _serial()
    assert emulator.receive(b'$INFO,10*23\r\n', 0.0) == b'$INFO,10,fma-emu-1.0,9,250000*09\r\n'
    assert emulator.receive(b'$PING,9*05\r\n', 0.0) == b'$ACK,9*5C\r\n'
    assert emulator.receive(b'$VENT,8*1D\r\n', 0.0) == b'$ACK,8*5D\r\n'
    assert emulator.core.vented


def test_bad_lines_get_the_right_nak():
    emulator = _serial()
    assert emulator.receive(b'$PING,9*06\r\n', 0.0) == b'$NAK,9,CHK*3D\r\n'
    # 8 pressures instead of 9: FMT
    body = 'SET,3,1,2,3,4,5,6,7,8'
    line = f'${body}*{_xor(body):02X}\r\n'.encode()
    assert decode_board_line(emulator.receive(line, 0.0)).body() == 'NAK,3,FMT'
    # above the board's 250 kPa: RANGE, and the set-points stay as they were
    body = 'SET,4,0,0,0,0,0,0,0,0,300000'
    line = f'${body}*{_xor(body):02X}\r\n'.encode()
    assert decode_board_line(emulator.receive(line, 0.0)).body() == 'NAK,4,RANGE'
    assert not emulator.core.setpoints.any()
    # an unreadable seq cannot be NAKed: no reply at all
    assert emulator.receive(f'$PING,zz*{_xor("PING,zz"):02X}\r\n'.encode(), 0.0) == b''
    counters = emulator.counters
    assert (counters.checksum_errors, counters.format_errors, counters.range_errors) == (1, 2, 1)


def _xor(body: str) -> int:
    value = 0
    for byte in body.encode():
        value ^= byte
    return value


def test_nak_ed_lines_do_not_feed_the_watchdog():
    emulator = _serial()
    emulator.receive(b'$SET,7,100000,0,0,0,50000,0,0,0,250000*46\r\n', 0.0)
    for t in np.arange(0.1, 0.7, 0.1):
        emulator.receive(b'$PING,9*06\r\n', float(t))  # bad checksum every 100 ms
    emulator.poll(0.7)
    assert emulator.core.watchdog_tripped


def test_status_lines_are_periodic_and_carry_the_flags():
    emulator = _serial()
    lines = [emulator.poll(t / 100) for t in range(0, 100)]  # 1 s polled every 10 ms
    sent = [decode_board_line(line) for line in lines if line]
    assert 24 <= len(sent) <= 26  # 25 Hz
    assert all(isinstance(s, Status) for s in sent)
    assert sent[-1].flags & FLAG_WATCHDOG_VENTED  # nobody fed the watchdog


def test_misbehaviour_drops_corrupts_and_pollutes():
    dropping = _serial(Misbehaviour(drop_replies=1.0))
    assert dropping.receive(b'$PING,9*05\r\n', 0.0) == b''
    assert dropping.counters.replies_dropped == 1
    assert dropping.poll(0.0)  # STA is not a reply: still sent

    corrupting = _serial(Misbehaviour(corrupt_checksums=1.0))
    line = corrupting.receive(b'$PING,9*05\r\n', 0.0)
    try:
        decode_board_line(line)
    except ChecksumError:
        pass
    else:
        raise AssertionError(f'{line!r} should have a bad checksum')

    polluting = _serial(Misbehaviour(garbage=1.0))
    stream = b''.join(polluting.receive(b'$PING,9*05\r\n', 0.0) for _ in range(20))
    framer = LineFramer()
    decoded = []
    for line in framer.feed(stream):
        with contextlib.suppress(ValueError):
            decoded.append(decode_board_line(line))
    assert framer.garbage_bytes > 0
    assert decoded.count(Ack(9)) >= 15  # garbage containing '$' may eat a few

    silent = _serial(Misbehaviour(silent=True))
    assert silent.receive(b'$VENT,8*1D\r\n', 0.0) == b''
    assert silent.poll(1.0) == b''
    assert silent.core.vent_commands == 1  # it still obeys


def _can() -> CanBoardEmulator:
    return CanBoardEmulator(BoardCore(BoardConfig(), 0.0))


def test_can_setpoints_apply_per_finger_and_state_comes_back():
    emulator = _can()
    for frame in encode_setpoints([1000, 2000, 3000, 0, 0, 0, 0, 0, 90000], seq=1):
        emulator.receive(frame, 0.0)
    assert emulator.core.setpoints.tolist() == [1000, 2000, 3000, 0, 0, 0, 0, 0, 90000]
    frames = emulator.poll(0.0)
    decoded = [decode_board_frame(f) for f in frames]
    assert [d.finger for d in decoded if isinstance(d, StateFrame)] == [1, 2, 3]
    assert any(f.arbitration_id == 0x701 for f in frames)


def test_can_board_clamps_instead_of_naking():
    emulator = _can()
    for frame in encode_setpoints([600_000] + [0] * 8, seq=1):
        emulator.receive(frame, 0.0)
    assert emulator.core.setpoints[0] == 250_000
    assert emulator.clamped_values == 1


def test_can_watchdog_is_fed_only_by_the_host_heartbeat():
    emulator = _can()
    for frame in encode_setpoints([50_000] * 9, seq=1):
        emulator.receive(frame, 0.0)
    for t in np.arange(0.1, 0.8, 0.1):
        for frame in encode_setpoints([50_000] * 9, seq=1):  # repeats without heartbeat
            emulator.receive(frame, float(t))
    assert emulator.core.watchdog_tripped
    # repeats of the old update (same seq) keep it vented; a new update re-arms it
    emulator.receive(encode_host_heartbeat(1), 0.8)
    for frame in encode_setpoints([50_000] * 9, seq=1):
        emulator.receive(frame, 0.8)
    assert emulator.core.vented
    for frame in encode_setpoints([40_000] * 9, seq=2):
        emulator.receive(frame, 0.85)
    assert not emulator.core.vented
    emulator.receive(encode_vent(3), 0.9)
    assert emulator.core.vented


def test_can_ignores_malformed_and_foreign_frames():
    emulator = _can()
    emulator.receive(CanFrame(0x101, b'\x01'), 0.0)
    emulator.receive(CanFrame(0x555, b'\x01\x02'), 0.0)
    assert emulator.format_errors == 1
    assert len(emulator.received) == 0
