"""At most one log line per kind of event per period, and the next line says what was held back.

A publisher that sends a bad command 50 times a second must not flood the log, and two kinds
of bad command that alternate must not let each other through: the throttle keeps one clock
per kind (an unknown chamber name, a NaN, ...), not the last message text. No ROS here; time
is passed in (seconds on any monotonic clock).
"""

from __future__ import annotations

from collections import Counter


class LogThrottle:
    """Lets the first line of each ``kind`` through, then one per ``period`` seconds.

    :meth:`line` returns the text to log, with the number of lines of that kind held back
    since the last one appended, or None to stay quiet.
    """

    def __init__(self, period: float = 5.0) -> None:
        self.period = period
        self._last: dict[str, float] = {}
        self._held: Counter[str] = Counter()
        self.suppressed = 0  # lines held back in all, for diagnostics

    def line(self, kind: str, text: str, now: float) -> str | None:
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
