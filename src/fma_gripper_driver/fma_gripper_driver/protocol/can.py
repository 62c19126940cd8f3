"""Codec of the valve board's CAN protocol, version 1 (docs/architecture.md).

Classic 11-bit identifiers, little-endian, pressures as uint16 in units of 10 Pa, one frame
per finger (chambers a, b, c). Frames are plain ``(arbitration_id, data)`` values so the codec
needs no CAN library; the backends convert to and from ``can.Message``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import struct

import numpy as np

from grasp_common.chambers import CHAMBER_COUNT, CHAMBERS_PER_FINGER, FINGER_COUNT

PA_PER_UNIT = 10
MAX_UNITS = 0xFFFF
SEQ_MODULO = 256

SETPOINT_BASE_ID = 0x100  # + finger (1..3), host → board
STATE_BASE_ID = 0x180  # + finger (1..3), board → host
VENT_ID = 0x080  # host → board, [seq]
HOST_HEARTBEAT_ID = 0x700  # host → board, [seq], every 100 ms
BOARD_HEARTBEAT_ID = 0x701  # board → host, [seq]

_TRIPLE = struct.Struct('<HHHB')  # three uint16 pressures, then a uint8 (seq or flags)


class CanFormatError(ValueError):
    """A frame with a known identifier but a malformed payload."""


@dataclass(frozen=True)
class CanFrame:
    arbitration_id: int
    data: bytes


@dataclass(frozen=True)
class SetPointFrame:
    finger: int  # 1..3
    pressures_pa: tuple[int, int, int]
    seq: int


@dataclass(frozen=True)
class VentFrame:
    seq: int


@dataclass(frozen=True)
class HostHeartbeat:
    seq: int


@dataclass(frozen=True)
class StateFrame:
    finger: int  # 1..3
    pressures_pa: tuple[int, int, int]
    flags: int  # the bits of fma_gripper_driver.protocol.flags


@dataclass(frozen=True)
class BoardHeartbeat:
    seq: int


HostFrame = SetPointFrame | VentFrame | HostHeartbeat
BoardFrame = StateFrame | BoardHeartbeat


def pa_to_units(pressure_pa: float) -> int:
    """Pa → 10 Pa units; raises for values a uint16 cannot hold (the host clamps first)."""
    units = round(pressure_pa / PA_PER_UNIT)
    if not 0 <= units <= MAX_UNITS:
        raise ValueError(
            f'{pressure_pa} Pa does not fit the CAN range [0, {MAX_UNITS * PA_PER_UNIT}] Pa'
        )
    return units


def saturate_units(pressure_pa: float) -> int:
    """Pa → 10 Pa units, saturated (a measured slight vacuum reads 0)."""
    return int(np.clip(round(pressure_pa / PA_PER_UNIT), 0, MAX_UNITS))


def _check_finger(finger: int) -> None:
    if not 1 <= finger <= FINGER_COUNT:
        raise ValueError(f'finger {finger} outside 1..{FINGER_COUNT}')


def encode_setpoints(pressures_pa: Sequence[float] | np.ndarray, seq: int) -> list[CanFrame]:
    """Three frames ``0x101..0x103`` carrying all nine set-points and the same seq."""
    if len(pressures_pa) != CHAMBER_COUNT:
        raise ValueError(f'need {CHAMBER_COUNT} set-points, got {len(pressures_pa)}')
    frames = []
    for finger in range(1, FINGER_COUNT + 1):
        chunk = pressures_pa[(finger - 1) * CHAMBERS_PER_FINGER : finger * CHAMBERS_PER_FINGER]
        units = [pa_to_units(p) for p in chunk]
        frames.append(
            CanFrame(SETPOINT_BASE_ID + finger, _TRIPLE.pack(*units, seq % SEQ_MODULO))
        )
    return frames


def encode_vent(seq: int) -> CanFrame:
    return CanFrame(VENT_ID, bytes([seq % SEQ_MODULO]))


def encode_host_heartbeat(seq: int) -> CanFrame:
    return CanFrame(HOST_HEARTBEAT_ID, bytes([seq % SEQ_MODULO]))


def encode_state(finger: int, pressures_pa: Sequence[float] | np.ndarray, flags: int) -> CanFrame:
    """Board → host: measured pressures of one finger (saturated to the uint16 range)."""
    _check_finger(finger)
    units = [saturate_units(p) for p in pressures_pa]
    return CanFrame(STATE_BASE_ID + finger, _TRIPLE.pack(*units, flags & 0xFF))


def encode_board_heartbeat(seq: int) -> CanFrame:
    return CanFrame(BOARD_HEARTBEAT_ID, bytes([seq % SEQ_MODULO]))


def _unpack_triple(frame: CanFrame) -> tuple[tuple[int, int, int], int]:
    if len(frame.data) != _TRIPLE.size:
        raise CanFormatError(
            f'frame 0x{frame.arbitration_id:03X} has {len(frame.data)} bytes, '
            f'expected {_TRIPLE.size}'
        )
    a, b, c, last = _TRIPLE.unpack(bytes(frame.data))
    return (a * PA_PER_UNIT, b * PA_PER_UNIT, c * PA_PER_UNIT), last


def _single_byte(frame: CanFrame) -> int:
    if len(frame.data) != 1:
        raise CanFormatError(
            f'frame 0x{frame.arbitration_id:03X} has {len(frame.data)} bytes, expected 1'
        )
    return frame.data[0]


def decode_host_frame(frame: CanFrame) -> HostFrame | None:
    """What a board receives; ``None`` for identifiers that are not ours (shared bus)."""
    arbitration_id = frame.arbitration_id
    if SETPOINT_BASE_ID + 1 <= arbitration_id <= SETPOINT_BASE_ID + FINGER_COUNT:
        pressures, seq = _unpack_triple(frame)
        return SetPointFrame(arbitration_id - SETPOINT_BASE_ID, pressures, seq)
    if arbitration_id == VENT_ID:
        return VentFrame(_single_byte(frame))
    if arbitration_id == HOST_HEARTBEAT_ID:
        return HostHeartbeat(_single_byte(frame))
    return None


def decode_board_frame(frame: CanFrame) -> BoardFrame | None:
    """What the host receives; ``None`` for identifiers that are not ours."""
    arbitration_id = frame.arbitration_id
    if STATE_BASE_ID + 1 <= arbitration_id <= STATE_BASE_ID + FINGER_COUNT:
        pressures, flags = _unpack_triple(frame)
        return StateFrame(arbitration_id - STATE_BASE_ID, pressures, flags)
    if arbitration_id == BOARD_HEARTBEAT_ID:
        return BoardHeartbeat(_single_byte(frame))
    return None


class StateAssembler:
    """Joins the three per-finger state frames into one nine-chamber reading.

    A reading exists once every finger has reported; ``flags`` is the OR of the fingers'
    flags, since any finger's alarm is the board's alarm.
    """

    def __init__(self) -> None:
        self._pressures = np.zeros(CHAMBER_COUNT)
        self._flags = [0] * FINGER_COUNT
        self._seen = [False] * FINGER_COUNT

    def reset(self) -> None:
        self._seen = [False] * FINGER_COUNT
        self._flags = [0] * FINGER_COUNT

    def add(self, frame: StateFrame) -> bool:
        """Store one finger's frame; return whether a complete reading is now available."""
        _check_finger(frame.finger)
        start = (frame.finger - 1) * CHAMBERS_PER_FINGER
        self._pressures[start : start + CHAMBERS_PER_FINGER] = frame.pressures_pa
        self._flags[frame.finger - 1] = frame.flags
        self._seen[frame.finger - 1] = True
        return all(self._seen)

    @property
    def complete(self) -> bool:
        return all(self._seen)

    def pressures_pa(self) -> np.ndarray:
        return self._pressures.copy()

    def flags(self) -> int:
        combined = 0
        for flags in self._flags:
            combined |= flags
        return combined
