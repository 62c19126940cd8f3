"""Timing of a bag replay: when each message goes out and how it is restamped (no ROS here).

Bag time (log times, ns) maps to wall time by ``rate``: the first message played goes out
when the replay starts, every later one ``(t - t_first) / rate`` after it. Restamping moves
header stamps the same way, so messages that shared a stamp (an image and its camera info)
still share one, and stamp differences shrink with the rate like the timing does.

The replay's time source (``bag_play --clock``, as ``ros2 bag play --clock``) is the same
mapping read backwards: at wall time ``w`` the bag has reached ``t_first + (w - w_start) *
rate``, so a message goes out exactly when ``/clock`` reaches its log time, and a graph with
``use_sim_time`` runs on the bag's time, scaled by the rate.
"""

from __future__ import annotations

from dataclasses import dataclass, field


class PlaybackError(ValueError):
    """A bad playback option (rate, offset, remapping)."""


def parse_remaps(items: list[str] | None) -> dict[str, str]:
    """['old:=new', ...] → {'/old': '/new'} (leading slashes added as topics have them)."""
    remaps: dict[str, str] = {}
    for item in items or []:
        source, separator, target = item.partition(':=')
        if not separator or not source.strip() or not target.strip():
            raise PlaybackError(f'remapping {item!r}: write it as old:=new')
        source, target = (n.strip() if n.strip().startswith('/') else '/' + n.strip()
                          for n in (source, target))
        remaps[source] = target
    return remaps


@dataclass
class PlaybackClock:
    """One pass over a bag: bag time → wall time, and original stamps → new stamps.

    ``start_offset_ns`` skips the beginning of the bag: messages logged less than that
    after the bag's first message are not played. Times are ints (ns) throughout.
    """

    rate: float = 1.0
    start_offset_ns: int = 0
    _bag_start: int | None = field(default=None, init=False)
    _first_played: int | None = field(default=None, init=False)
    _wall_start: int = field(default=0, init=False)
    _stamp_epoch: int = field(default=0, init=False)
    _stamp_base: int | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        if not self.rate > 0 or self.rate != self.rate or self.rate == float('inf'):
            raise PlaybackError(f'rate {self.rate}: must be a positive number')
        if self.start_offset_ns < 0:
            raise PlaybackError('start offset must be zero or positive')

    def plays(self, log_time_ns: int) -> bool:
        """Whether this message is played (it is at or after the start offset)."""
        if self._bag_start is None:
            self._bag_start = log_time_ns
        return log_time_ns - self._bag_start >= self.start_offset_ns

    def due(self, log_time_ns: int, wall_now_ns: int, wall_epoch_ns: int) -> int:
        """Wall time (on the caller's monotonic clock, ns) at which to publish the message.

        The first played message is due now; it also fixes ``wall_epoch_ns`` (the system
        time at that moment) as the origin of restamped stamps.
        """
        if self._first_played is None:
            self._first_played = log_time_ns
            self._wall_start = wall_now_ns
            self._stamp_epoch = wall_epoch_ns
        return self._wall_start + round((log_time_ns - self._first_played) / self.rate)

    def bag_time(self, wall_now_ns: int) -> int | None:
        """The bag time (log time, ns) the replay has reached at ``wall_now_ns`` (the
        caller's monotonic clock); None before the first message of the pass is due."""
        if self._first_played is None:
            return None
        return self._first_played + round((wall_now_ns - self._wall_start) * self.rate)

    def restamp(self, stamp_ns: int) -> int:
        """The new stamp of a message whose header had ``stamp_ns``: the first one stamped
        becomes the replay's start time, later ones keep their distance divided by rate."""
        if self._stamp_base is None:
            self._stamp_base = stamp_ns
        return self._stamp_epoch + round((stamp_ns - self._stamp_base) / self.rate)


@dataclass
class ClockTicks:
    """When to publish ``/clock``: ``hz`` times a wall second, from the start of each pass.

    ``start(now)`` when the first message of a pass is due (that tick goes out with it);
    ``due(now)`` is True once per tick reached, and ticks missed while the player was busy
    are skipped rather than sent in a burst. ``next_ns`` bounds the player's sleeps.
    """

    hz: float
    next_ns: int | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        if not self.hz > 0 or self.hz == float('inf'):
            raise PlaybackError(f'clock rate {self.hz}: must be a positive number of Hz')

    @property
    def period_ns(self) -> int:
        return max(1, round(1e9 / self.hz))

    def start(self, wall_now_ns: int) -> None:
        self.next_ns = wall_now_ns

    def due(self, wall_now_ns: int) -> bool:
        if self.next_ns is None or wall_now_ns < self.next_ns:
            return False
        missed = (wall_now_ns - self.next_ns) // self.period_ns
        self.next_ns += (missed + 1) * self.period_ns
        return True
