"""Timing of a bag replay: when each message goes out and how it is restamped (no ROS here).

Bag time (log times, ns) maps to wall time by ``rate``: the first message played goes out
when the replay starts, every later one ``(t - t_first) / rate`` after it. Restamping moves
header stamps the same way, so messages that shared a stamp (an image and its camera info)
still share one, and stamp differences shrink with the rate like the timing does.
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

    def restamp(self, stamp_ns: int) -> int:
        """The new stamp of a message whose header had ``stamp_ns``: the first one stamped
        becomes the replay's start time, later ones keep their distance divided by rate."""
        if self._stamp_base is None:
            self._stamp_base = stamp_ns
        return self._stamp_epoch + round((stamp_ns - self._stamp_base) / self.rate)
