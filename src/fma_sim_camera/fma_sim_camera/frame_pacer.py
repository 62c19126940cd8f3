"""How many frames a paced source owes at each tick of its timer: one, or two after a late tick.

The frame timer is an rcl timer. When its callback starts more than a period late (the
process had no CPU for that long), rcl does not call it twice: it skips the missed tick. The
simulated world advances one frame a tick, so each skipped tick slowed the world against the
wall clock and was a frame no one ever saw: beside a busy process at 60 Hz the simulated
camera made 54.6-59.3 frames a second, 59.7-60.0 with the frames of late ticks made too
(``bench/live_loop.py``, three runs of each, taking turns). A real camera does not skip: its
frames wait in the driver's buffers and a late driver takes them out one after the other. A
tick that comes a period or more late therefore makes the frame it missed as well, up to
:data:`MAX_FRAMES_A_TICK` frames (a longer stall loses the rest, as a camera's full buffers
do); :attr:`FramePacer.caught_up` and :attr:`FramePacer.lost` count both.

Times are seconds on the timer's clock (the node's ROS clock: with ``use_sim_time`` it can
stand still or jump back; a jump back starts the schedule again). No ROS here.
"""

from __future__ import annotations

import math

#: Frames one tick may make: its own and the one a single late tick missed.
MAX_FRAMES_A_TICK = 2


class FramePacer:
    """The nominal schedule of a timer of ``period_s`` seconds, and how far a tick is behind it.

    The schedule is anchored on the earliest tick seen (timer callbacks are never early, only
    late), so scheduling jitter alone never makes an extra frame.
    """

    def __init__(self, period_s: float, max_frames: int = MAX_FRAMES_A_TICK) -> None:
        if max_frames < 1:
            raise ValueError(f'max_frames must be at least 1, got {max_frames}')
        self.period_s = _checked(period_s)
        self.max_frames = int(max_frames)
        self._due: float | None = None  # the nominal time of the next frame
        self.caught_up = 0  # frames made for ticks the timer skipped
        self.lost = 0  # frames of ticks skipped beyond what a tick may make

    def frames_due(self, now: float) -> int:
        """Frames to make at a tick at ``now``: 1, or more when the tick is a period late."""
        period = self.period_s
        # The first tick; one earlier than the schedule (anchored on a late tick), or the
        # clock jumped back: the schedule starts from this tick.
        if self._due is None or now < self._due:
            self._due = now + period
            return 1
        behind = int((now - self._due) // period) + 1  # nominal times passed, this one's too
        frames = min(behind, self.max_frames)
        self.caught_up += frames - 1
        self.lost += behind - frames
        self._due += behind * period
        return frames

    def restart(self, period_s: float | None = None) -> None:
        """Start the schedule again at the next tick (a new rate, a restarted timer)."""
        if period_s is not None:
            self.period_s = _checked(period_s)
        self._due = None


def _checked(period_s: float) -> float:
    if not (math.isfinite(period_s) and period_s > 0.0):
        raise ValueError(f'period must be a positive number of seconds, got {period_s}')
    return float(period_s)
