"""The rate frames really arrive at, measured rather than assumed (cameras round, drop, stall).

Times are seconds on the caller's clock: the node's ROS clock, which with ``use_sim_time``
can stand still (a paused replay) or jump back (a replay started again).
"""

from __future__ import annotations

from collections import deque


class RateMeter:
    """Frames per second over the last ``window`` seconds."""

    def __init__(self, window: float = 2.0) -> None:
        self.window = window
        self._stamps: deque[float] = deque()

    def tick(self, now: float) -> None:
        if self._stamps and now < self._stamps[-1]:  # the clock jumped back: start again
            self._stamps.clear()
        self._stamps.append(now)
        while self._stamps and now - self._stamps[0] > self.window:
            self._stamps.popleft()

    def rate(self, now: float | None = None) -> float:
        if now is not None and self._stamps and now < self._stamps[-1]:
            self._stamps.clear()  # the clock jumped back: nothing measured since
        if now is not None:
            while self._stamps and now - self._stamps[0] > self.window:
                self._stamps.popleft()
        if len(self._stamps) < 2:
            return 0.0
        span = self._stamps[-1] - self._stamps[0]
        return (len(self._stamps) - 1) / span if span > 0.0 else 0.0

    def reset(self) -> None:
        self._stamps.clear()
