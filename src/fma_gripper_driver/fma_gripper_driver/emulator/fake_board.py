"""Valve-board emulator logic: the serial and CAN front-ends of :class:`BoardCore`.

No I/O here: the serial emulator takes received bytes and returns the bytes to send, the CAN
emulator takes frames and returns frames, each with the time passed in. The runners in
:mod:`fma_gripper_driver.emulator.runners` connect them to a pty or a python-can bus.

The emulator can misbehave on purpose, to exercise a driver: drop replies, put garbage bytes
on the line, corrupt checksums, go silent (transmit nothing, still obey what it receives).
Disconnecting is the runner's business (it closes the pty or leaves the bus).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import random

import numpy as np

from fma_gripper_driver.emulator.board_model import BoardCore
from fma_gripper_driver.protocol.can import (
    CanFormatError,
    CanFrame,
    HostHeartbeat,
    SetPointFrame,
    VentFrame,
    decode_host_frame,
    encode_board_heartbeat,
    encode_state,
)
from fma_gripper_driver.protocol.serial import (
    Ack,
    BoardMessage,
    HostMessage,
    InfoReply,
    InfoRequest,
    LineFramer,
    Nak,
    Ping,
    ProtocolError,
    SetPoints,
    Status,
    Vent,
    checksum,
    decode_host_line,
    encode,
)
from grasp_common.chambers import CHAMBER_COUNT, CHAMBERS_PER_FINGER, FINGER_COUNT

GARBAGE_ALPHABET = bytes(range(256))


@dataclass
class Misbehaviour:
    """What the emulator does wrong on purpose (probabilities per outgoing line or reply)."""

    drop_replies: float = 0.0  # ACK / NAK / INFO not sent
    garbage: float = 0.0  # random bytes before an outgoing line
    corrupt_checksums: float = 0.0  # an outgoing line with a wrong checksum
    silent: bool = False  # transmit nothing at all

    def validate(self) -> None:
        for name in ('drop_replies', 'garbage', 'corrupt_checksums'):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f'{name} is a probability in [0, 1], got {value}')


@dataclass
class EmulatorCounters:
    lines_received: int = 0
    checksum_errors: int = 0
    format_errors: int = 0
    range_errors: int = 0
    replies_dropped: int = 0
    garbage_sent: int = 0
    checksums_corrupted: int = 0
    states_sent: int = 0


class SerialBoardEmulator:
    """The board's side of the serial protocol."""

    def __init__(
        self,
        core: BoardCore,
        misbehaviour: Misbehaviour | None = None,
        state_period_s: float = 0.04,
        seed: int | None = None,
        history: int = 1000,
    ) -> None:
        self.core = core
        self.misbehaviour = misbehaviour or Misbehaviour()
        self.misbehaviour.validate()
        self.state_period_s = state_period_s
        self.counters = EmulatorCounters()
        self.received: deque[HostMessage] = deque(maxlen=history)
        self._framer = LineFramer()
        # One stream per kind of misbehaviour, so a seed gives the same drop pattern
        # whatever the timing of the STA lines in between.
        base = random.Random(seed)
        self._drop_rng, self._corrupt_rng, self._garbage_rng = (
            random.Random(base.random()) for _ in range(3)
        )
        self._next_state = 0.0

    def reset_link(self) -> None:
        """A new connection: forget half-received lines."""
        self._framer.reset()

    @property
    def next_state_due(self) -> float:
        """When :meth:`poll` will next emit a STA line (the emulator's clock)."""
        return self._next_state

    # ---- input ---------------------------------------------------------------------------

    def receive(self, data: bytes, now: float) -> bytes:
        """Bytes from the host; returns the reply bytes to transmit."""
        out = bytearray()
        for line in self._framer.feed(data):
            for message in self.handle_line(line, now):
                out += self._transmit(message, reply=True)
        return bytes(out)

    def handle_line(self, line: bytes, now: float) -> list[BoardMessage]:
        """One framed line in, the board's replies out (before misbehaviour)."""
        self.counters.lines_received += 1
        try:
            message = decode_host_line(line, max_pa=self.core.config.max_setpoint_pa)
        except ProtocolError as error:
            counter = {'CHK': 'checksum_errors', 'FMT': 'format_errors'}.get(
                error.code.value, 'range_errors'
            )
            setattr(self.counters, counter, getattr(self.counters, counter) + 1)
            if error.seq is None:
                return []
            return [Nak(error.seq, error.code)]
        self.received.append(message)
        self.core.feed_watchdog(now)
        if isinstance(message, SetPoints):
            self.core.apply_setpoints(np.asarray(message.pressures, dtype=float), now)
        elif isinstance(message, Vent):
            self.core.vent(now)
        elif isinstance(message, InfoRequest):
            return [
                InfoReply(
                    message.seq,
                    self.core.config.firmware,
                    CHAMBER_COUNT,
                    int(self.core.config.max_setpoint_pa),
                )
            ]
        elif not isinstance(message, Ping):  # pragma: no cover - parse_host_body is exhaustive
            return []
        return [Ack(message.seq)]

    # ---- output --------------------------------------------------------------------------

    def status(self, now: float) -> Status:
        pressures = self.core.pressures(now)
        return Status(
            self.core.board_ms(now),
            tuple(round(float(p)) for p in pressures),
            self.core.flags(),
        )

    def poll(self, now: float) -> bytes:
        """Advance the board; the periodic STA line when it is due."""
        self.core.advance(now)
        if now < self._next_state:
            return b''
        self._next_state = max(self._next_state + self.state_period_s, now)
        self.counters.states_sent += 1
        return self._transmit(self.status(now), reply=False)

    def _transmit(self, message: BoardMessage, reply: bool) -> bytes:
        behaviour = self.misbehaviour
        if behaviour.silent:
            return b''
        if reply and behaviour.drop_replies and self._drop_rng.random() < behaviour.drop_replies:
            self.counters.replies_dropped += 1
            return b''
        line = encode(message)
        if behaviour.corrupt_checksums and self._corrupt_rng.random() < behaviour.corrupt_checksums:
            self.counters.checksums_corrupted += 1
            body = message.body()
            line = f'${body}*{checksum(body) ^ 0x5A:02X}\r\n'.encode('ascii')
        if behaviour.garbage and self._garbage_rng.random() < behaviour.garbage:
            self.counters.garbage_sent += 1
            length = self._garbage_rng.randint(1, 40)
            junk = bytes(self._garbage_rng.choice(GARBAGE_ALPHABET) for _ in range(length))
            line = junk + line
        return line


class CanBoardEmulator:
    """The board's side of the CAN protocol (no replies: it just reports).

    The host repeats its set-points with every heartbeat, with the seq of the update they
    belong to; after a watchdog or over-pressure trip the board ignores repeats (same seq)
    and stays vented until a new update (new seq) arrives, as the serial board does.
    """

    def __init__(
        self,
        core: BoardCore,
        misbehaviour: Misbehaviour | None = None,
        state_period_s: float = 0.04,
        heartbeat_period_s: float = 0.1,
        history: int = 1000,
    ) -> None:
        self.core = core
        self.misbehaviour = misbehaviour or Misbehaviour()
        self.state_period_s = state_period_s
        self.heartbeat_period_s = heartbeat_period_s
        self.received: deque[SetPointFrame | VentFrame | HostHeartbeat] = deque(maxlen=history)
        self.format_errors = 0
        self.clamped_values = 0
        self._next_state = 0.0
        self._next_heartbeat = 0.0
        self._heartbeat_seq = 0
        self._last_seq: list[int | None] = [None] * FINGER_COUNT

    def receive(self, frame: CanFrame, now: float) -> None:
        self.core.advance(now)  # a trip due before this frame happens first
        try:
            decoded = decode_host_frame(frame)
        except CanFormatError:
            self.format_errors += 1
            return
        if decoded is None:
            return
        self.received.append(decoded)
        if isinstance(decoded, HostHeartbeat):
            self.core.feed_watchdog(now)
        elif isinstance(decoded, VentFrame):
            self.core.vent(now)
        elif isinstance(decoded, SetPointFrame):
            finger = decoded.finger - 1
            tripped = self.core.watchdog_tripped or self.core.over_pressure_tripped
            if tripped and decoded.seq == self._last_seq[finger]:
                return  # a repeat of the set-points from before the trip: stay vented
            self._last_seq[finger] = decoded.seq
            setpoints = self.core.setpoints.copy()
            start = finger * CHAMBERS_PER_FINGER
            requested = np.asarray(decoded.pressures_pa, dtype=float)
            limit = self.core.config.max_setpoint_pa
            self.clamped_values += int(np.count_nonzero(requested > limit))
            setpoints[start : start + CHAMBERS_PER_FINGER] = np.minimum(requested, limit)
            if self.core.vented and not np.any(setpoints):
                return  # zeros while vented change nothing: keep the trip flags visible
            self.core.apply_setpoints(setpoints, now)

    def poll(self, now: float) -> list[CanFrame]:
        self.core.advance(now)
        frames: list[CanFrame] = []
        if now >= self._next_state:
            self._next_state = max(self._next_state + self.state_period_s, now)
            pressures = self.core.pressures(now)
            flags = self.core.flags()
            for finger in range(1, FINGER_COUNT + 1):
                start = (finger - 1) * CHAMBERS_PER_FINGER
                frames.append(
                    encode_state(finger, pressures[start : start + CHAMBERS_PER_FINGER], flags)
                )
        if now >= self._next_heartbeat:
            self._next_heartbeat = max(self._next_heartbeat + self.heartbeat_period_s, now)
            self._heartbeat_seq = (self._heartbeat_seq + 1) % 256
            frames.append(encode_board_heartbeat(self._heartbeat_seq))
        if self.misbehaviour.silent:
            return []
        return frames
