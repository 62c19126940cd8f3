"""Counted, rate-limited warnings: one line per kind per period, saying how many were dropped.

A node that drops bad input (oversize polygons, say) must say so without flooding its log at
the rate of the flood: it warns at the first drop of a kind, then at most once per
``period_s`` for that kind, with how many it dropped since its last line and in all. The
caller gives the time (a monotonic clock), so this is plain data. No ROS here.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class _Kind:
    total: int = 0
    unreported: int = 0
    last_warning: float | None = None


@dataclass(frozen=True)
class DropReport:
    """What a warning line reports of one kind."""

    kind: str
    since_last: int  # drops since the previous line (this one included)
    total: int  # drops of this kind in all
    period_s: float


class CountedWarnings:
    """Counts drops by kind; :meth:`drop` returns a :class:`DropReport` when a line is due."""

    def __init__(self, period_s: float = 5.0) -> None:
        self.period_s = period_s
        self._kinds: dict[str, _Kind] = {}

    def drop(self, kind: str, now: float) -> DropReport | None:
        """Count one drop of ``kind`` at ``now`` (s); the warning to log, if one is due."""
        state = self._kinds.setdefault(kind, _Kind())
        state.total += 1
        state.unreported += 1
        if state.last_warning is not None and now - state.last_warning < self.period_s:
            return None
        warning = DropReport(kind, state.unreported, state.total, self.period_s)
        state.last_warning, state.unreported = now, 0
        return warning

    def total(self, kind: str | None = None) -> int:
        """Drops of ``kind`` in all (of every kind when None)."""
        if kind is not None:
            return self._kinds[kind].total if kind in self._kinds else 0
        return sum(state.total for state in self._kinds.values())
