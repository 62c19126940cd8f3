"""At most one log line per kind of event per period, and the next line says what was held back.

A publisher that sends a bad command 50 times a second, or floods a topic with oversize
polygons, must not flood the log, and two kinds of event that alternate must not let each
other through: the throttle keeps one clock per kind (an unknown chamber name, a NaN, oversize
polygons on one topic, ...), not the last message text. It also counts every event by kind,
logged or not, for diagnostics. No ROS here; time is passed in (seconds on a monotonic clock).
"""

from __future__ import annotations

from collections import Counter


class LogThrottle:
    """Lets the first line of each ``kind`` through, then one per ``period`` seconds.

    :meth:`line` returns the text to log, with the number of lines of that kind held back
    since the last one appended, or None to stay quiet. A clock that goes back lets the next
    line through rather than silencing the kind until it catches up.
    """

    def __init__(self, period: float = 5.0) -> None:
        self.period = period
        self._last: dict[str, float] = {}
        self._held: Counter[str] = Counter()
        self._seen: Counter[str] = Counter()
        self.suppressed = 0  # lines held back in all, for diagnostics

    def line(self, kind: str, text: str, now: float) -> str | None:
        """Count one event of ``kind`` at ``now``; the line to log, or None."""
        self._seen[kind] += 1
        last = self._last.get(kind)
        if last is not None and 0.0 <= now - last < self.period:
            self._held[kind] += 1
            self.suppressed += 1
            return None
        self._last[kind] = now
        held = self._held.pop(kind, 0)
        if held:
            since = '' if last is None else f' in the last {now - last:.1f} s'
            return f'{text} (and {held} more like it{since}, not logged)'
        return text

    def total(self, kind: str | None = None) -> int:
        """Events of ``kind`` counted so far, logged or not (of every kind when None)."""
        return self._seen[kind] if kind is not None else sum(self._seen.values())
