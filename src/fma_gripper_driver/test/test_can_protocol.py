"""The CAN codec against hand-written frames (10 Pa units, little-endian)."""

from __future__ import annotations

import numpy as np
import pytest

from fma_gripper_driver.protocol.can import (
    BoardHeartbeat,
    CanFormatError,
    CanFrame,
    HostHeartbeat,
    SetPointFrame,
    StateAssembler,
    StateFrame,
    VentFrame,
    decode_board_frame,
    decode_host_frame,
    encode_board_heartbeat,
    encode_host_heartbeat,
    encode_setpoints,
    encode_state,
    encode_vent,
    pa_to_units,
)


def test_setpoints_are_three_frames_of_uint16_tens_of_pa_and_the_seq():
    pressures = [100000, 10, 0, 655350, 2560, 1230, 0, 0, 250000]
    frames = encode_setpoints(pressures, seq=0x2A)
    assert frames == [
        # 100000 Pa = 10000 = 0x2710; 10 Pa = 1; 0
        CanFrame(0x101, bytes([0x10, 0x27, 0x01, 0x00, 0x00, 0x00, 0x2A])),
        # 655350 Pa = 0xFFFF; 2560 Pa = 256 = 0x0100; 1230 Pa = 123 = 0x7B
        CanFrame(0x102, bytes([0xFF, 0xFF, 0x00, 0x01, 0x7B, 0x00, 0x2A])),
        # 250000 Pa = 25000 = 0x61A8
        CanFrame(0x103, bytes([0x00, 0x00, 0x00, 0x00, 0xA8, 0x61, 0x2A])),
    ]
    assert decode_host_frame(frames[0]) == SetPointFrame(1, (100000, 10, 0), 0x2A)
    assert decode_host_frame(frames[2]) == SetPointFrame(3, (0, 0, 250000), 0x2A)


def test_vent_and_heartbeats_carry_the_seq():
    assert encode_vent(300) == CanFrame(0x080, bytes([300 % 256]))
    assert encode_host_heartbeat(5) == CanFrame(0x700, b'\x05')
    assert encode_board_heartbeat(6) == CanFrame(0x701, b'\x06')
    assert decode_host_frame(CanFrame(0x080, b'\x07')) == VentFrame(7)
    assert decode_host_frame(CanFrame(0x700, b'\x08')) == HostHeartbeat(8)
    assert decode_board_frame(CanFrame(0x701, b'\x09')) == BoardHeartbeat(9)


def test_state_frames_carry_pressures_and_flags():
    frame = encode_state(2, [12340, 0, 99990], 0x05)
    assert frame == CanFrame(0x182, bytes([0xD2, 0x04, 0x00, 0x00, 0x0F, 0x27, 0x05]))
    assert decode_board_frame(frame) == StateFrame(2, (12340, 0, 99990), 0x05)


def test_measured_vacuum_and_overflow_saturate_on_the_board_side():
    frame = encode_state(1, [-500, 700000, 6], 0)
    assert decode_board_frame(frame).pressures_pa == (0, 655350, 10)


def test_host_setpoints_out_of_range_are_refused():
    with pytest.raises(ValueError, match='does not fit'):
        pa_to_units(-20)
    with pytest.raises(ValueError, match='does not fit'):
        encode_setpoints([700000] + [0] * 8, 0)
    with pytest.raises(ValueError, match='need 9'):
        encode_setpoints([0] * 8, 0)


def test_malformed_and_foreign_frames():
    with pytest.raises(CanFormatError, match='expected 7'):
        decode_host_frame(CanFrame(0x101, b'\x00\x01'))
    with pytest.raises(CanFormatError, match='expected 1'):
        decode_host_frame(CanFrame(0x080, b''))
    with pytest.raises(CanFormatError):
        decode_board_frame(CanFrame(0x183, bytes(8)))
    assert decode_host_frame(CanFrame(0x104, bytes(7))) is None  # finger 4 does not exist
    assert decode_board_frame(CanFrame(0x123, b'')) is None
    assert decode_host_frame(CanFrame(0x181, bytes(7))) is None  # a board frame


def test_assembler_needs_all_three_fingers_and_ors_the_flags():
    assembler = StateAssembler()
    assert not assembler.add(StateFrame(1, (10, 20, 30), 0))
    assert not assembler.add(StateFrame(3, (70, 80, 90), 0x02))
    assert assembler.add(StateFrame(2, (40, 50, 60), 0x01))
    assert assembler.pressures_pa().tolist() == [10, 20, 30, 40, 50, 60, 70, 80, 90]
    assert assembler.flags() == 0x03
    assembler.reset()
    assert not assembler.complete
    np.testing.assert_array_equal(assembler.pressures_pa()[:3], [10, 20, 30])
