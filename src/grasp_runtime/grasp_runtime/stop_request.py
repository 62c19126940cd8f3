"""A stop signal (SIGINT, SIGTERM) remembered, for a process that spins an executor itself.

Python runs a signal handler between two bytecodes, and that includes the bytecodes of a
message's Python constructor, which rclpy's C++ calls while it takes a message. An exception
raised there (``KeyboardInterrupt``) does not come out of ``spin_once`` as itself: pybind11
turns it into ``RuntimeError: Unable to convert call argument '0' to Python object`` (seen in
CI: the demo, stopped by Ctrl-C, ended with that traceback and exit 1 instead of 130). So a
process that owns its context (``SignalHandlerOptions.NO``) and its loop records the signal
in the handler and looks at it between spins, where stopping is safe.

The same holds for every signal after the first: ``ros2 launch`` without a terminal forwards
SIGINT, so Ctrl-C reaches each node twice, and the second one used to land in
``destroy_node`` (the driver's vent) or in the recorder's last compression. Later signals
are counted and otherwise ignored: the process is already stopping.
"""

from __future__ import annotations

from collections.abc import Callable
import signal
from types import FrameType
from typing import Any

# What signal.signal returns and accepts: a handler, SIG_DFL / SIG_IGN, or None.
_Handler = Callable[[int, FrameType | None], Any] | int | None


class StopRequestedError(Exception):
    """A stop signal arrived; the message is the signal's name (``SIGINT``, ``SIGTERM``)."""


class StopRequest:
    """While entered, SIGINT and SIGTERM set :attr:`signal_name` instead of raising.

    ``with StopRequest() as stop: while ...: executor.spin_once(0.1); stop.raise_if_requested()``
    The handlers in place before are restored on exit. A second signal changes nothing but
    :attr:`count`: the first one is what the process is already acting on.

    ``keep_after_stop=True`` (a process's ``main()``): once a stop was requested, SIGINT and
    SIGTERM are ignored (``SIG_IGN``) after the block instead of restored, until the process
    has exited. Not the recording handler: Python's finalisation resets a Python handler to
    the operating system's default (the process dies of the signal, exit -2) but leaves
    ``SIG_IGN`` in place, and a Python process takes tens of milliseconds to finalise.
    """

    def __init__(self, signals: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM),
                 *, keep_after_stop: bool = False) -> None:
        self.signals = signals
        self.keep_after_stop = keep_after_stop
        self.signal_name: str | None = None
        self.count = 0  # stop signals received in all, the first one included
        self._previous: dict[signal.Signals, _Handler] = {}

    def _record(self, signum: int, frame: FrameType | None) -> None:
        # Runs between two bytecodes of whatever the main thread does: only assignments.
        self.count += 1
        if self.signal_name is None:
            self.signal_name = signal.Signals(signum).name

    @property
    def requested(self) -> bool:
        return self.signal_name is not None

    def raise_if_requested(self) -> None:
        """Raise :class:`StopRequestedError` if a stop signal has arrived."""
        if self.signal_name is not None:
            raise StopRequestedError(self.signal_name)

    def __enter__(self) -> StopRequest:
        for sig in self.signals:
            self._previous[sig] = signal.signal(sig, self._record)
        return self

    def __exit__(self, *exc_info: object) -> None:
        ignore = self.keep_after_stop and self.requested
        for sig, handler in self._previous.items():
            signal.signal(sig, signal.SIG_IGN if ignore else handler)
        self._previous.clear()
