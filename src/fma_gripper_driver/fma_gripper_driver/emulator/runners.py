"""Connect the board emulators to real I/O: a pty for serial, a python-can bus for CAN.

Each runner owns one thread. ``disconnect()`` simulates an unplugged cable: the pty's master
side is closed (the driver's reads then fail with "device reports readiness to read but
returned no data", its writes with EIO) and, after the given time, a new pty is opened. A new
pty has a new path, so a runner given ``link_path`` keeps a symlink pointing at the current
one, as udev's ``/dev/serial/by-id`` links do for a re-plugged USB adapter.
"""

from __future__ import annotations

from collections.abc import Callable
import contextlib
import errno
import os
from pathlib import Path
import select
import threading
import time
import tty

import can

from fma_gripper_driver.backends.can_bus import from_message, open_bus, to_message
from fma_gripper_driver.emulator.fake_board import CanBoardEmulator, SerialBoardEmulator


class PtyBoardServer:
    """Runs a :class:`SerialBoardEmulator` on the master side of a pty."""

    def __init__(
        self,
        emulator: SerialBoardEmulator,
        link_path: str | Path | None = None,
        clock: Callable[[], float] = time.monotonic,
        on_port: Callable[[str], None] | None = None,
    ) -> None:
        self.emulator = emulator
        self.link_path = Path(link_path) if link_path is not None else None
        self.clock = clock
        self.on_port = on_port
        self.pty_path: str | None = None
        self.dropped_bytes = 0
        self.connections = 0
        self._master: int | None = None
        self._slave: int | None = None
        self._lock = threading.Lock()
        self._requests: list[tuple[str, float | None]] = []
        self._reopen_at: float | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> str:
        """What a driver opens: the symlink if there is one, else the pty's path."""
        if self.link_path is not None:
            return str(self.link_path)
        if self.pty_path is None:
            raise RuntimeError('the server is not started')
        return self.pty_path

    @property
    def connected(self) -> bool:
        return self._master is not None

    def start(self) -> str:
        self._open()
        self._thread = threading.Thread(target=self._run, name='fake-board-pty', daemon=True)
        self._thread.start()
        return self.port

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._close_pty()
        if self.link_path is not None:
            with contextlib.suppress(FileNotFoundError):
                self.link_path.unlink()

    def disconnect(self, duration: float | None = None) -> None:
        """Unplug now; plug back in (a new pty) after ``duration`` s, or never if None."""
        with self._lock:
            self._requests.append(('disconnect', duration))

    def reconnect(self) -> None:
        with self._lock:
            self._requests.append(('reconnect', None))

    # ---- pty -----------------------------------------------------------------------------

    def _open(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no line discipline, before anything is written
        os.set_blocking(master, False)
        path = os.ttyname(slave)
        self._master, self._slave = master, slave
        self.pty_path = path
        self.connections += 1
        self.emulator.reset_link()
        if self.link_path is not None:
            temporary = self.link_path.with_name(self.link_path.name + '.tmp')
            with contextlib.suppress(FileNotFoundError):
                temporary.unlink()
            os.symlink(path, temporary)
            os.replace(temporary, self.link_path)
        if self.on_port is not None:
            self.on_port(self.port)

    def _close_pty(self) -> None:
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = None

    def _write(self, data: bytes) -> None:
        while data and self._master is not None:
            try:
                written = os.write(self._master, data)
            except BlockingIOError:
                # Nobody reads the other side: a UART transmits into the void.
                self.dropped_bytes += len(data)
                return
            except OSError as error:
                if error.errno in (errno.EIO, errno.EBADF):
                    self.dropped_bytes += len(data)
                    return
                raise
            data = data[written:]

    def _handle_requests(self, now: float) -> None:
        with self._lock:
            requests, self._requests = self._requests, []
        for kind, duration in requests:
            if kind == 'disconnect':
                self._close_pty()
                self._reopen_at = None if duration is None else now + duration
            elif kind == 'reconnect' and self._master is None:
                self._reopen_at = now

    def _run(self) -> None:
        while not self._stop.is_set():
            now = self.clock()
            self._handle_requests(now)
            if self._master is None:
                if self._reopen_at is not None and now >= self._reopen_at:
                    self._reopen_at = None
                    self._open()
                else:
                    self.emulator.core.advance(now)
                    self._stop.wait(0.01)
                continue
            wait = min(0.01, max(0.0, self.emulator.next_state_due - now))
            try:
                readable, _, _ = select.select([self._master], [], [], wait)
            except (OSError, ValueError):
                readable = []
            if readable:
                try:
                    data = os.read(self._master, 4096)
                except (BlockingIOError, InterruptedError):
                    data = b''
                except OSError:
                    data = b''
                if data:
                    self._write(self.emulator.receive(data, self.clock()))
            self._write(self.emulator.poll(self.clock()))


class CanBoardServer:
    """Runs a :class:`CanBoardEmulator` on a python-can bus."""

    def __init__(
        self,
        emulator: CanBoardEmulator,
        interface: str,
        channel: str,
        bitrate: int = 500_000,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.emulator = emulator
        self.interface = interface
        self.channel = channel
        self.bitrate = bitrate
        self.clock = clock
        self.send_errors = 0
        self._bus = None
        self._off_bus_until: float | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._bus = open_bus(self.interface, self.channel, self.bitrate)
        self._thread = threading.Thread(target=self._run, name='fake-board-can', daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._bus is not None:
            with contextlib.suppress(Exception):
                self._bus.shutdown()
            self._bus = None

    def disconnect(self, duration: float | None = None) -> None:
        """Leave the bus (hear and send nothing) for ``duration`` s, or for good if None."""
        self._off_bus_until = float('inf') if duration is None else self.clock() + duration

    def reconnect(self) -> None:
        self._off_bus_until = None

    @property
    def connected(self) -> bool:
        return self._off_bus_until is None or self.clock() >= self._off_bus_until

    def _run(self) -> None:
        bus = self._bus
        while not self._stop.is_set():
            try:
                message = bus.recv(timeout=0.01)
            except (can.CanError, OSError, ValueError):
                message = None
            now = self.clock()
            if not self.connected:
                self.emulator.core.advance(now)
                continue
            if message is not None:
                frame = from_message(message)
                if frame is not None:
                    self.emulator.receive(frame, now)
            for frame in self.emulator.poll(now):
                try:
                    bus.send(to_message(frame), timeout=0.05)
                except (can.CanError, OSError):
                    self.send_errors += 1
