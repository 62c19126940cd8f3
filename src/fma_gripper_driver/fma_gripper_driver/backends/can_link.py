"""``can`` backend: the CAN protocol over python-can (socketcan for real boards, virtual in tests).

CAN has no acknowledgements in this protocol, so the link is judged by what the board sends:
the link is up while board frames (state 0x181..0x183 or heartbeat 0x701) keep arriving, and
lost after ``link_timeout`` without one or at the first bus error. The writer thread sends the
host heartbeat (0x700) every ``heartbeat_period`` and the set-points whenever they change (with
a new seq) and again with every heartbeat (same seq), so a lost frame heals itself while a
board that tripped can tell a repeat from a new command. The heartbeat is only sent while the
driver's control loop keeps calling :meth:`send_setpoints`: a hung driver lets the board vent.
"""

from __future__ import annotations

from collections.abc import Callable
import contextlib
import threading
import time
from typing import Any

import can
import numpy as np

from fma_gripper_driver.backends.base import (
    Backend,
    BackendError,
    BoardInfo,
    BoardState,
    LinkLostError,
)
from fma_gripper_driver.backends.can_bus import from_message, open_bus, to_message
from fma_gripper_driver.protocol.can import (
    MAX_UNITS,
    PA_PER_UNIT,
    CanFormatError,
    CanFrame,
    StateAssembler,
    StateFrame,
    decode_board_frame,
    encode_host_heartbeat,
    encode_setpoints,
    encode_vent,
)
from grasp_common.chambers import CHAMBER_COUNT


class CanBackend(Backend):
    kind = 'can'

    def __init__(
        self,
        interface: str,
        channel: str,
        bitrate: int = 500_000,
        heartbeat_period: float = 0.1,
        link_timeout: float = 0.5,
        clock: Callable[[], float] = time.monotonic,
        bus_factory: Callable[[str, str, int], Any] = open_bus,
        loop_timeout: float = 0.25,
    ) -> None:
        super().__init__()
        self.loop_timeout = loop_timeout
        self._last_service = clock()
        self.interface = interface
        self.channel = channel
        self.bitrate = bitrate
        self.heartbeat_period = heartbeat_period
        self.link_timeout = link_timeout
        self.clock = clock
        self._bus_factory = bus_factory
        self._bus: Any = None
        self._stop = threading.Event()
        self._reader: threading.Thread | None = None
        self._writer: threading.Thread | None = None
        self._tx_lock = threading.Lock()
        self._seq = 0
        self._heartbeat_seq = 0
        self._assembler = StateAssembler()
        self._state: BoardState | None = None
        self._state_lock = threading.Lock()
        self._last_heard: float | None = None
        self._heard = threading.Event()
        self._work = threading.Condition()
        self._wanted = np.zeros(CHAMBER_COUNT)
        self._dirty = False

    @property
    def hardware_id(self) -> str:
        return f'{self.interface}:{self.channel}'

    def connect(self) -> BoardInfo:
        self.close()
        self._clear_lost()
        try:
            self._bus = self._bus_factory(self.interface, self.channel, self.bitrate)
        except (can.CanError, OSError, ValueError, ImportError) as error:
            raise BackendError(
                f'cannot open CAN bus {self.interface}:{self.channel}: {error}'
            ) from None
        self._stop.clear()
        self._last_service = self.clock()
        self._heard.clear()
        self._last_heard = None
        self._assembler.reset()
        with self._state_lock:
            self._state = None
        self._reader = threading.Thread(
            target=self._guarded(self._read_loop, 'reader'), name='can-reader', daemon=True
        )
        self._reader.start()
        self._writer = threading.Thread(
            target=self._guarded(self._write_loop, 'writer'), name='can-writer', daemon=True
        )
        self._writer.start()
        if not self._heard.wait(self.link_timeout):
            self.close()
            raise BackendError(
                f'no valve board on CAN {self.interface}:{self.channel}: no frame from it '
                f'within {self.link_timeout} s'
            )
        self.counters.connects += 1
        return BoardInfo('can', CHAMBER_COUNT, float(MAX_UNITS * PA_PER_UNIT))

    def close(self) -> None:
        self._stop.set()
        with self._work:
            self._work.notify_all()
        for thread in (self._writer, self._reader):
            if thread is not None and thread is not threading.current_thread():
                thread.join(timeout=2.0)
        self._writer = self._reader = None
        if self._bus is not None:
            with contextlib.suppress(Exception):
                self._bus.shutdown()
            self._bus = None

    # ---- what the driver asks for --------------------------------------------------------

    def send_setpoints(self, pressures_pa: np.ndarray) -> None:
        reason = self.lost_reason()
        if reason is not None or self._bus is None:
            raise LinkLostError(reason or 'not connected')
        wanted = np.asarray(pressures_pa, dtype=float)
        with self._work:
            self._last_service = self.clock()
            if not np.array_equal(wanted, self._wanted):
                self._wanted = wanted.copy()
                self._dirty = True
                self._work.notify_all()

    def vent(self, timeout: float) -> bool:
        if self._bus is None or self.lost_reason() is not None:
            return False
        with self._work:
            self._wanted = np.zeros(CHAMBER_COUNT)
            self._dirty = False
        try:
            with self._tx_lock:
                self._send(encode_vent(self._next_seq()))
                for frame in encode_setpoints(np.zeros(CHAMBER_COUNT), self._seq):
                    self._send(frame)
        except LinkLostError:
            return False
        return True

    def read_state(self) -> BoardState | None:
        with self._state_lock:
            return self._state

    def lost_reason(self) -> str | None:
        reason = super().lost_reason()
        if reason is None and self._bus is not None and self._last_heard is not None:
            silence = self.clock() - self._last_heard
            if silence > self.link_timeout:
                self._mark_lost(
                    f'no frame from the board on {self.hardware_id} for {silence:.2f} s'
                )
                reason = super().lost_reason()
        return reason

    # ---- threads -------------------------------------------------------------------------

    def _next_seq(self) -> int:
        self._seq = (self._seq + 1) % 256
        return self._seq

    def _send(self, frame: CanFrame) -> None:
        try:
            self._bus.send(to_message(frame), timeout=0.05)
        except (can.CanError, OSError, AttributeError) as error:
            self.counters.write_errors += 1
            self._mark_lost(f'CAN send on {self.hardware_id} failed: {error}')
            raise LinkLostError(str(error)) from None
        self.counters.tx_messages += 1

    def _write_loop(self) -> None:
        next_heartbeat = self.clock()
        while not self._stop.is_set():
            with self._work:
                while not self._stop.is_set():
                    remaining = next_heartbeat - self.clock()
                    if self._dirty or remaining <= 0:
                        break
                    self._work.wait(remaining)
                if self._stop.is_set():
                    return
                wanted = self._wanted.copy()
                changed = self._dirty
                self._dirty = False
            now = self.clock()
            heartbeat_due = now >= next_heartbeat
            if heartbeat_due and now - self._last_service > self.loop_timeout:
                # The driver's loop has stopped calling: no heartbeat, the board vents.
                heartbeat_due = False
                next_heartbeat = now + 0.02
                if not changed:
                    continue
            try:
                with self._tx_lock:
                    if heartbeat_due:
                        self._heartbeat_seq = (self._heartbeat_seq + 1) % 256
                        self._send(encode_host_heartbeat(self._heartbeat_seq))
                    # seq names an update: repeats (with the heartbeat) keep it
                    seq = self._next_seq() if changed else self._seq
                    for frame in encode_setpoints(wanted, seq):
                        self._send(frame)
            except LinkLostError:
                return
            if heartbeat_due:
                next_heartbeat = self.clock() + self.heartbeat_period

    def _read_loop(self) -> None:
        bus = self._bus
        while not self._stop.is_set():
            try:
                message = bus.recv(timeout=0.05)
            except (can.CanError, OSError, ValueError) as error:
                if self._stop.is_set():
                    break
                self.counters.read_errors += 1
                self._mark_lost(f'CAN receive on {self.hardware_id} failed: {error}')
                break
            if message is None:
                continue
            frame = from_message(message)
            if frame is None:
                continue
            try:
                decoded = decode_board_frame(frame)
            except CanFormatError:
                self.counters.format_errors += 1
                continue
            if decoded is None:
                continue
            now = self.clock()
            self.counters.rx_messages += 1
            self._last_heard = now
            self._heard.set()
            if isinstance(decoded, StateFrame) and self._assembler.add(decoded):
                state = BoardState(self._assembler.pressures_pa(), self._assembler.flags(), now)
                with self._state_lock:
                    self._state = state
