"""A thread that polls a camera until stopped, whatever the camera does.

A camera's read blocks until its next frame (and a reopen can take seconds), so it must not
run in the ROS executor. The loop polls, hands each frame on as soon as it arrives, waits
for the next retry when the camera is down, and turns any exception (a driver fault, a
failing publish) into an error event plus a pause of ``recover()`` seconds: the thread only
ends when stopped.
"""

from __future__ import annotations

from collections.abc import Callable
import threading
import time
from typing import Generic, TypeVar

from fma_sim_camera.frame_source import EventSink, SourceEvent

T = TypeVar('T')

#: Unexpected errors are reported as errors at most this often (then as debug messages).
ERROR_INTERVAL = 5.0


class CaptureThread(Generic[T]):
    """Runs ``poll`` in a daemon thread: frames to ``deliver``, events to ``report``.

    ``poll()`` returns (frame or None, events); ``idle()`` how long until a retry is due
    when it gave no frame; ``recover()`` releases the camera after an unexpected error and
    says how long to wait before polling again; ``release()`` runs when the thread ends.
    """

    def __init__(self, name: str, poll: Callable[[], tuple[T | None, list[SourceEvent]]],
                 idle: Callable[[], float], recover: Callable[[], float],
                 release: Callable[[], None], deliver: Callable[[T], None],
                 report: EventSink, clock: Callable[[], float] = time.monotonic) -> None:
        self.name = name
        self._poll, self._idle, self._recover, self._release = poll, idle, recover, release
        self._deliver, self._report, self._clock = deliver, report, clock
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='capture', daemon=True)
        self._last_error_report: float | None = None

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> bool:
        """Ask the loop to end and wait for it; False if it is still stuck in a read."""
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=timeout)
        return not self._thread.is_alive()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                frame, events = self._poll()
                for event in events:
                    self._report(event)
                if frame is not None:
                    if not self._stop.is_set():
                        self._deliver(frame)
                else:
                    self._stop.wait(min(0.1, max(self._idle(), 0.005)))
            except Exception as error:  # a driver fault must not end the capture
                self._unexpected(error)
        self._release()

    def _unexpected(self, error: Exception) -> None:
        now = self._clock()
        quiet = (self._last_error_report is not None
                 and now - self._last_error_report < ERROR_INTERVAL)
        if not quiet:
            self._last_error_report = now
        self._report(SourceEvent('debug' if quiet else 'error',
                                 f'{self.name}: unexpected capture error: {error!r}'))
        self._stop.wait(self._recover())
