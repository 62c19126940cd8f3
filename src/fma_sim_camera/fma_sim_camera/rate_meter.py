"""The rate frames really arrive at, measured rather than assumed (cameras round, drop, stall)."""

from __future__ import annotations

from collections import deque


class RateMeter:
    """Frames per second over the last ``window`` seconds."""

    def __init__(self, window: float = 2.0) -> None:
        self.window = window
        self._stamps: deque[float] = deque()

    def tick(self, now: float) -> None:
        self._stamps.append(now)
        while self._stamps and now - self._stamps[0] > self.window:
            self._stamps.popleft()

    def rate(self, now: float | None = None) -> float:
        if now is not None:
            while self._stamps and now - self._stamps[0] > self.window:
                self._stamps.popleft()
        if len(self._stamps) < 2:
            return 0.0
        span = self._stamps[-1] - self._stamps[0]
        return (len(self._stamps) - 1) / span if span > 0.0 else 0.0

    def reset(self) -> None:
        self._stamps.clear()
