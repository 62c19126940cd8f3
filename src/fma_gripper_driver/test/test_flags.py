"""The board status flags: the wire values both protocols carry, and their names."""

from __future__ import annotations

from fma_gripper_driver.protocol.can import decode_board_frame, encode_state
from fma_gripper_driver.protocol.flags import (
    FLAG_OVER_PRESSURE,
    FLAG_SUPPLY_LOW,
    FLAG_WATCHDOG_VENTED,
    describe_flags,
    flag_names,
)
from fma_gripper_driver.protocol.serial import Status, decode_board_line, encode


def test_flag_bits_are_those_of_the_protocol_page():
    # docs/architecture.md: bit0 vented by watchdog, bit1 over-pressure, bit2 supply low.
    assert (FLAG_WATCHDOG_VENTED, FLAG_OVER_PRESSURE, FLAG_SUPPLY_LOW) == (0x01, 0x02, 0x04)


def test_flags_have_names():
    assert flag_names(0) == []
    assert flag_names(FLAG_WATCHDOG_VENTED | FLAG_OVER_PRESSURE | FLAG_SUPPLY_LOW) == [
        'vented by watchdog', 'over-pressure', 'supply low',
    ]
    assert flag_names(0x10) == ['unknown bits 0x10']


def test_describe_flags_says_unknown_none_or_the_names():
    assert describe_flags(None) == 'unknown'
    assert describe_flags(0) == 'none'
    assert describe_flags(FLAG_OVER_PRESSURE | 0x20) == 'over-pressure, unknown bits 0x20'


def test_both_codecs_carry_the_same_bits():
    flags = FLAG_WATCHDOG_VENTED | FLAG_SUPPLY_LOW
    line = encode(Status(0, (0,) * 9, flags))
    assert line.endswith(b',05*' + line[-4:-2] + b'\r\n')
    assert decode_board_line(line).flags == flags
    assert decode_board_frame(encode_state(1, (0, 0, 0), flags)).flags == flags
