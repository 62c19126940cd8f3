"""The one interface every valve-board backend (sim, serial, CAN) offers the driver.

The driver core only ever talks to a :class:`Backend`, so it cannot tell a simulated board
from a real one. A backend is a link: it connects, sends set-points (latest value wins; it
decides what to put on the wire and keeps the board's watchdog fed), vents, reports the last
measured state, and says when and why the link broke. Recovery (back-off, re-connect, vent
first) is the driver core's job, not the backend's.
"""

from __future__ import annotations

import abc
from collections import Counter
from collections.abc import Callable
import contextlib
from dataclasses import dataclass, field
import threading

import numpy as np


class BackendError(Exception):
    """The backend cannot reach a board; the message says what to check."""


class LinkLostError(BackendError):
    """The link broke while in use (unplugged, board silent, write failed)."""


@dataclass(frozen=True)
class BoardInfo:
    """What a board says about itself when the link comes up."""

    firmware: str
    chambers: int
    max_pa: float


@dataclass(frozen=True)
class BoardState:
    """One reading of the board: gauge pressures in Pa (wire order) and its flags."""

    pressures_pa: np.ndarray
    flags: int
    received_at: float  # the backend's clock (monotonic seconds)
    board_ms: int | None = None


@dataclass
class LinkCounters:
    """Everything that went wrong (or was retried) on a link, for diagnostics."""

    connects: int = 0
    tx_messages: int = 0
    rx_messages: int = 0
    retries: int = 0
    ack_timeouts: int = 0
    checksum_errors: int = 0
    format_errors: int = 0
    garbage_bytes: int = 0
    overlong_lines: int = 0
    unexpected_replies: int = 0
    write_errors: int = 0
    read_errors: int = 0
    naks: Counter = field(default_factory=Counter)

    def as_dict(self) -> dict[str, int]:
        values = {
            name: getattr(self, name)
            for name in self.__dataclass_fields__
            if name != 'naks'
        }
        for code in ('CHK', 'FMT', 'RANGE'):
            values[f'nak_{code.lower()}'] = self.naks.get(code, 0)
        return values


class Backend(abc.ABC):
    """A link to one valve board."""

    #: 'sim', 'serial' or 'can'
    kind: str = ''

    def __init__(self) -> None:
        self.counters = LinkCounters()
        self._lost_reason: str | None = None
        self._lost_lock = threading.Lock()

    @property
    @abc.abstractmethod
    def hardware_id(self) -> str:
        """Where the board is (port, interface:channel), for logs and diagnostics."""

    @abc.abstractmethod
    def connect(self) -> BoardInfo:
        """Open the link and check that a board answers; raises :class:`BackendError`.

        The board is not yet vented when this returns: the caller vents first.
        """

    @abc.abstractmethod
    def close(self) -> None:
        """Stop the link's threads and release the port or bus (idempotent)."""

    @abc.abstractmethod
    def send_setpoints(self, pressures_pa: np.ndarray) -> None:
        """Make these nine set-points (Pa, already clamped) the board's; never blocks long.

        Raises :class:`LinkLostError` when the link is down.
        """

    @abc.abstractmethod
    def vent(self, timeout: float) -> bool:
        """Vent every chamber; return once the board confirmed it (False if it did not)."""

    def emergency_vent(self) -> None:
        """Best effort, no confirmation, never raises: used when the link is already failing."""
        with contextlib.suppress(Exception):  # best effort by design
            self.vent(0.0)

    @abc.abstractmethod
    def read_state(self) -> BoardState | None:
        """The latest reading of the board, or ``None`` before the first one."""

    def lost_reason(self) -> str | None:
        """Why the link broke, or ``None`` while it is fine."""
        with self._lost_lock:
            return self._lost_reason

    def _mark_lost(self, reason: str) -> None:
        with self._lost_lock:
            if self._lost_reason is None:
                self._lost_reason = reason

    def _guarded(self, body: Callable[[], None], name: str) -> Callable[[], None]:
        """A thread body that turns an unexpected exception into a lost link, not silence."""

        def run() -> None:
            try:
                body()
            except Exception as error:
                self._mark_lost(f'internal error in the {name} thread: {error!r}')

        return run

    def _clear_lost(self) -> None:
        with self._lost_lock:
            self._lost_reason = None
