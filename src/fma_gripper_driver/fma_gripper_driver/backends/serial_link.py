"""``serial`` backend: the ASCII line protocol over pyserial (a device, a pty, socket://, loop://).

Two threads per connection:

* the reader cuts the byte stream into lines (resynchronising after garbage), keeps the
  latest ``STA`` and hands replies to the request that waits for them;
* the writer sends what is due, newest first: a pending VENT, else changed set-points, else a
  PING when nothing else was sent for ``heartbeat_period`` (the board's watchdog wants a valid
  line every 500 ms). The PING is only sent while the driver's control loop keeps calling
  :meth:`send_setpoints`: a driver whose loop hangs stops the heartbeat, and the board vents.

Every request waits ``ack_timeout`` for its ACK (same seq) and is resent up to ``max_retries``
times (a NAK CHK is resent at once); after that the link counts as lost. A read or write error
(unplug: "device reports readiness to read but returned no data", EIO) loses it at once.
"""

from __future__ import annotations

from collections.abc import Callable
import contextlib
from functools import partial
import threading
import time
from typing import Any

import numpy as np
import serial

from fma_gripper_driver.backends.base import (
    Backend,
    BackendError,
    BoardInfo,
    BoardState,
    LinkLostError,
)
from fma_gripper_driver.protocol.serial import (
    Ack,
    ChecksumError,
    HostMessage,
    InfoReply,
    InfoRequest,
    LineFramer,
    Nak,
    NakCode,
    Ping,
    ProtocolError,
    Reply,
    SetPoints,
    Status,
    Vent,
    decode_board_line,
    encode,
    next_seq,
)
from grasp_common.chambers import CHAMBER_COUNT

READ_TIMEOUT_S = 0.02
WRITE_TIMEOUT_S = 0.5
LOOP_TIMEOUT_S = 0.25  # no send_setpoints() for this long: the driver's loop is stuck


class BoardRejectedError(BackendError):
    """The board answered NAK FMT or RANGE: resending the same line cannot help."""


class SerialBackend(Backend):
    kind = 'serial'

    def __init__(
        self,
        port: str,
        baudrate: int = 115200,
        ack_timeout: float = 0.1,
        max_retries: int = 3,
        heartbeat_period: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
        serial_factory: Callable[..., Any] = serial.serial_for_url,
        loop_timeout: float = LOOP_TIMEOUT_S,
    ) -> None:
        super().__init__()
        self.loop_timeout = loop_timeout
        self._last_service = clock()
        self.port = port
        self.baudrate = baudrate
        self.ack_timeout = ack_timeout
        self.max_retries = max_retries
        self.heartbeat_period = heartbeat_period
        self.clock = clock
        self._serial_factory = serial_factory
        self._serial: Any = None
        self._framer = LineFramer()
        self._stop = threading.Event()
        self._reader: threading.Thread | None = None
        self._writer: threading.Thread | None = None
        self._seq = 0
        self._tx_lock = threading.Lock()
        # Reply matching: the one outstanding request and the reply that answers it.
        self._reply_lock = threading.Lock()
        self._pending: tuple[int, type] | None = None
        self._reply: Reply | None = None
        self._reply_event = threading.Event()
        # Work for the writer thread, newest value wins.
        self._work = threading.Condition()
        self._wanted: np.ndarray | None = None
        self._sent: np.ndarray | None = None
        self._vent_requested = 0
        self._vent_done = 0
        self._state: BoardState | None = None
        self._state_lock = threading.Lock()
        self.board_info: BoardInfo | None = None

    @property
    def hardware_id(self) -> str:
        return self.port

    # ---- life cycle ----------------------------------------------------------------------

    def connect(self) -> BoardInfo:
        self.close()
        self._clear_lost()
        try:
            self._serial = self._serial_factory(
                self.port,
                baudrate=self.baudrate,
                timeout=READ_TIMEOUT_S,
                write_timeout=WRITE_TIMEOUT_S,
                exclusive=True,
            )
        except (serial.SerialException, OSError, ValueError) as error:
            raise BackendError(f'cannot open serial port {self.port!r}: {error}') from None
        with contextlib.suppress(serial.SerialException, OSError, AttributeError):
            self._serial.reset_input_buffer()
        self._framer.reset()
        self._stop.clear()
        with self._state_lock:
            self._state = None
        with self._work:
            self._wanted = None
            self._sent = None
            self._last_service = self.clock()
        self._reader = threading.Thread(
            target=self._guarded(self._read_loop, 'reader'), name='serial-reader', daemon=True
        )
        self._reader.start()
        try:
            info = self._transact(InfoRequest)
        except (LinkLostError, BoardRejectedError) as error:
            self.close()
            raise BackendError(
                f'no valve board answers on {self.port!r} at {self.baudrate} baud '
                f'(INFO request: {error})'
            ) from None
        assert isinstance(info, InfoReply)
        if info.chambers != CHAMBER_COUNT:
            self.close()
            raise BackendError(
                f'the board on {self.port!r} reports {info.chambers} chambers; '
                f'this driver drives {CHAMBER_COUNT}'
            )
        self.board_info = BoardInfo(info.firmware, info.chambers, float(info.max_pa))
        self._writer = threading.Thread(
            target=self._guarded(self._write_loop, 'writer'), name='serial-writer', daemon=True
        )
        self._writer.start()
        self.counters.connects += 1
        return self.board_info

    def close(self) -> None:
        self._stop.set()
        with self._work:
            self._work.notify_all()
        self._reply_event.set()
        for thread in (self._writer, self._reader):
            if thread is not None and thread is not threading.current_thread():
                thread.join(timeout=2.0)
        self._writer = self._reader = None
        if self._serial is not None:
            with contextlib.suppress(Exception):
                self._serial.close()
            self._serial = None

    # ---- what the driver asks for --------------------------------------------------------

    def send_setpoints(self, pressures_pa: np.ndarray) -> None:
        reason = self.lost_reason()
        if reason is not None or self._serial is None:
            raise LinkLostError(reason or 'not connected')
        wanted = np.round(np.asarray(pressures_pa, dtype=float)).astype(int)
        with self._work:
            self._last_service = self.clock()
            if self._wanted is None or not np.array_equal(wanted, self._wanted):
                self._wanted = wanted
                self._work.notify_all()

    def vent(self, timeout: float) -> bool:
        if self._serial is None or self.lost_reason() is not None:
            return False
        deadline = self.clock() + timeout
        with self._work:
            self._vent_requested += 1
            ticket = self._vent_requested
            self._wanted = np.zeros(CHAMBER_COUNT, dtype=int)
            self._work.notify_all()
            while self._vent_done < ticket:
                remaining = deadline - self.clock()
                if remaining <= 0 or self.lost_reason() is not None or self._stop.is_set():
                    return False
                self._work.wait(remaining)
            return True

    def emergency_vent(self) -> None:
        """One VENT line written directly, no ACK awaited (the link is already failing)."""
        port = self._serial
        if port is None:
            return
        with contextlib.suppress(Exception):
            port.write(encode(Vent(self._seq)))
            port.flush()

    def read_state(self) -> BoardState | None:
        with self._state_lock:
            return self._state

    # ---- requests ------------------------------------------------------------------------

    def _write(self, line: bytes) -> None:
        try:
            self._serial.write(line)
        except (serial.SerialException, OSError) as error:
            self.counters.write_errors += 1
            self._mark_lost(f'write to {self.port} failed: {error}')
            raise LinkLostError(self.lost_reason()) from None
        self.counters.tx_messages += 1

    def _transact(self, build: Callable[[int], HostMessage]) -> Reply:
        """Send one request and wait for its reply, resending on timeout or NAK CHK."""
        with self._tx_lock:
            seq = self._seq
            self._seq = next_seq(seq)
            message = build(seq)
            expected = InfoReply if isinstance(message, InfoRequest) else Ack
            line = encode(message)
            kind = message.body().split(',', 1)[0]
            for attempt in range(1 + self.max_retries):
                if self._stop.is_set():
                    raise LinkLostError('link closed')
                if self.lost_reason() is not None:
                    raise LinkLostError(self.lost_reason())
                if attempt:
                    self.counters.retries += 1
                with self._reply_lock:
                    self._pending = (seq, expected)
                    self._reply = None
                    self._reply_event.clear()
                self._write(line)
                answered = self._reply_event.wait(self.ack_timeout)
                with self._reply_lock:
                    reply = self._reply
                    self._pending = None
                if not answered or reply is None:
                    if self._stop.is_set():
                        raise LinkLostError('link closed')
                    self.counters.ack_timeouts += 1
                    continue
                if isinstance(reply, Nak):
                    self.counters.naks[reply.code.value] += 1
                    if reply.code is NakCode.CHK:
                        continue
                    raise BoardRejectedError(
                        f'board refused {message.body()!r}: NAK {reply.code.value}'
                    )
                return reply
            reason = (
                f'no reply to {kind} seq {seq} from {self.port} after '
                f'{1 + self.max_retries} attempts of {self.ack_timeout * 1000:.0f} ms'
            )
            self._mark_lost(reason)
            raise LinkLostError(reason)

    # ---- threads -------------------------------------------------------------------------

    def _write_loop(self) -> None:
        next_heartbeat = self.clock() + self.heartbeat_period
        while not self._stop.is_set() and self.lost_reason() is None:
            with self._work:
                while True:
                    if self._stop.is_set():
                        return
                    vent_ticket = self._vent_requested
                    if vent_ticket > self._vent_done:
                        job = 'vent'
                        break
                    if self._wanted is not None and (
                        self._sent is None or not np.array_equal(self._wanted, self._sent)
                    ):
                        job = 'set'
                        wanted = self._wanted.copy()
                        break
                    now = self.clock()
                    remaining = next_heartbeat - now
                    if remaining <= 0:
                        if now - self._last_service <= self.loop_timeout:
                            job = 'ping'
                            break
                        # The driver's loop has stopped calling: stop the heartbeat too, so
                        # the board's watchdog vents as if the host were gone.
                        remaining = 0.02
                    self._work.wait(remaining)
            try:
                if job == 'vent':
                    self._transact(Vent)
                    with self._work:
                        self._vent_done = max(self._vent_done, vent_ticket)
                        self._sent = np.zeros(CHAMBER_COUNT, dtype=int)
                        self._work.notify_all()
                elif job == 'set':
                    pressures = tuple(int(p) for p in wanted)
                    self._transact(partial(SetPoints, pressures=pressures))
                    with self._work:
                        self._sent = wanted
                else:
                    self._transact(Ping)
            except LinkLostError:
                break
            except BoardRejectedError as error:
                # A set-point the board will not take: do not keep it inflated on old values.
                self._mark_lost(f'{error}; venting')
                break
            next_heartbeat = self.clock() + self.heartbeat_period
        with self._work:
            self._work.notify_all()

    def _read_loop(self) -> None:
        port = self._serial
        while not self._stop.is_set():
            try:
                waiting = port.in_waiting
                data = port.read(waiting if waiting > 0 else 1)
            except (serial.SerialException, OSError, TypeError, AttributeError) as error:
                if self._stop.is_set():
                    break
                self.counters.read_errors += 1
                self._mark_lost(f'read from {self.port} failed: {error}')
                self._reply_event.set()
                with self._work:
                    self._work.notify_all()
                break
            if not data:
                continue
            for line in self._framer.feed(data):
                self._handle_line(line)
            self.counters.garbage_bytes = self._framer.garbage_bytes
            self.counters.overlong_lines = (
                self._framer.overlong_lines + self._framer.truncated_lines
            )

    def _handle_line(self, line: bytes) -> None:
        try:
            message = decode_board_line(line)
        except ChecksumError:
            self.counters.checksum_errors += 1
            return
        except ProtocolError:
            self.counters.format_errors += 1
            return
        self.counters.rx_messages += 1
        if isinstance(message, Status):
            if len(message.pressures) != CHAMBER_COUNT:
                self.counters.format_errors += 1
                return
            state = BoardState(
                np.asarray(message.pressures, dtype=float),
                message.flags,
                self.clock(),
                message.board_ms,
            )
            with self._state_lock:
                self._state = state
            return
        with self._reply_lock:
            pending = self._pending
            matches = (
                pending is not None
                and message.seq == pending[0]
                and (isinstance(message, pending[1] | Nak))
                and self._reply is None
            )
            if matches:
                self._reply = message
                self._reply_event.set()
        if not matches:
            self.counters.unexpected_replies += 1
