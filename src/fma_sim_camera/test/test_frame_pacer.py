"""FramePacer: one frame a tick on time, the skipped tick's frame too when a tick is late."""

from __future__ import annotations

import pytest

from fma_sim_camera.frame_pacer import FramePacer

PERIOD = 1.0 / 60.0


def ticks(pacer: FramePacer, times: list[float]) -> list[int]:
    return [pacer.frames_due(t) for t in times]


def test_ticks_on_time_with_jitter_make_one_frame_each():
    pacer = FramePacer(PERIOD)
    jitter = [0.003, 0.0, 0.008, 0.001, 0.012, 0.0, 0.004]  # under a period, never early
    times = [k * PERIOD + j for k, j in enumerate(jitter)]
    assert ticks(pacer, times) == [1] * len(times)
    assert pacer.caught_up == pacer.lost == 0


def test_a_first_tick_anchored_late_makes_no_extra_frame_later():
    # The first tick came 10 ms late, the next ones on time: the schedule moves earlier.
    pacer = FramePacer(PERIOD)
    times = [0.010, PERIOD, 2 * PERIOD + 0.015, 3 * PERIOD]
    assert ticks(pacer, times) == [1, 1, 1, 1]


def test_a_tick_more_than_a_period_late_makes_the_skipped_ticks_frame():
    # rcl calls tick 3 25 ms late (> 16.7 ms) and skips tick 4: tick 3 makes two frames.
    pacer = FramePacer(PERIOD)
    times = [0.0, PERIOD, 2 * PERIOD, 3 * PERIOD + 0.025, 5 * PERIOD, 6 * PERIOD]
    assert ticks(pacer, times) == [1, 1, 1, 2, 1, 1]
    assert (pacer.caught_up, pacer.lost) == (1, 0)
    assert sum(ticks(FramePacer(PERIOD), times)) == 7  # every nominal frame 0..6 made


def test_a_longer_stall_loses_what_a_tick_may_not_make():
    pacer = FramePacer(PERIOD)
    times = [0.0, PERIOD, 4 * PERIOD + 0.002, 5 * PERIOD]  # ticks 2 and 3 skipped, 4 late
    assert ticks(pacer, times) == [1, 1, 2, 1]
    assert (pacer.caught_up, pacer.lost) == (1, 1)


def test_a_clock_jumping_back_starts_the_schedule_again():
    pacer = FramePacer(PERIOD)
    assert ticks(pacer, [10.0, 10.0 + PERIOD, 2.0, 2.0 + PERIOD]) == [1, 1, 1, 1]
    assert pacer.lost == 0


def test_restart_takes_a_new_period():
    pacer = FramePacer(PERIOD)
    ticks(pacer, [0.0, PERIOD])
    pacer.restart(1.0 / 30.0)
    assert ticks(pacer, [1.0, 1.0 + 1 / 30, 1.0 + 2 / 30 + 0.02]) == [1, 1, 1]


@pytest.mark.parametrize('period', [0.0, -1.0, float('nan'), float('inf')])
def test_a_bad_period_is_refused(period):
    with pytest.raises(ValueError, match='period'):
        FramePacer(period)
