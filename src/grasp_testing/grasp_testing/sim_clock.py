"""A ``/clock`` for tests of nodes started with ``use_sim_time:=true``, as a bag player gives one.

:class:`SimClock` publishes rosgraph_msgs/Clock from a thread of its own every ``period``
seconds of wall time. Sim time runs at ``rate`` times wall time from where it was set;
``rate`` 0 is a paused player, which keeps publishing the same time.
"""

from __future__ import annotations

import threading
import time

from rosgraph_msgs.msg import Clock

from grasp_common.stamps import NS_PER_S, ns_to_sec_nanosec


class SimClock:
    """``/clock`` on ``graph`` (a RosTestGraph); :meth:`close` stops it (also at tear-down)."""

    def __init__(self, graph, start_s: float = 100.0, rate: float = 0.0,
                 period: float = 0.01) -> None:
        self.publisher = graph.publisher(Clock, '/clock')
        self.period = period
        self._lock = threading.Lock()
        self._base_ns = round(start_s * NS_PER_S)
        self._since = time.monotonic()
        self._rate = rate
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> SimClock:
        self._thread = threading.Thread(target=self._run, name='sim-clock', daemon=True)
        self._thread.start()
        return self

    def now_ns(self) -> int:
        with self._lock:
            return self._base_ns + round((time.monotonic() - self._since) * self._rate * NS_PER_S)

    def now(self) -> float:
        return self.now_ns() / NS_PER_S

    def set_rate(self, rate: float) -> None:
        """Go on from the current time at ``rate`` × wall time (0: paused)."""
        with self._lock:
            now = time.monotonic()
            self._base_ns += round((now - self._since) * self._rate * NS_PER_S)
            self._since, self._rate = now, rate

    def advance(self, seconds: float) -> None:
        """Jump ahead by ``seconds`` of sim time (a paused player stepped)."""
        with self._lock:
            self._base_ns += round(seconds * NS_PER_S)

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            sec, nanosec = ns_to_sec_nanosec(self.now_ns())
            message = Clock()
            message.clock.sec, message.clock.nanosec = sec, nanosec
            try:
                self.publisher.publish(message)
            except Exception:  # the graph is being torn down
                return

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
