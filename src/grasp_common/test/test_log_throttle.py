"""LogThrottle: one line per kind per period, the held-back count in the next line."""

from __future__ import annotations

from grasp_common.log_throttle import LogThrottle


def test_alternating_kinds_do_not_let_each_other_through():
    throttle = LogThrottle(period=5.0)
    lines = []
    for step in range(40):  # every 0.25 s for 10 s, two kinds taking turns
        now = step * 0.25
        kind = 'unknown name' if step % 2 == 0 else 'not finite'
        line = throttle.line(kind, f'{kind} #{step}', now)
        if line is not None:
            lines.append((now, line))
    assert lines == [
        (0.0, 'unknown name #0'),
        (0.25, 'not finite #1'),
        (5.0, 'unknown name #20 (and 9 more like it in the last 5.0 s, not logged)'),
        (5.25, 'not finite #21 (and 9 more like it in the last 5.0 s, not logged)'),
    ]
    assert throttle.suppressed == 36
    assert throttle.total('unknown name') == throttle.total('not finite') == 20
    assert throttle.total() == 40 and throttle.total('never') == 0


def test_a_quiet_kind_is_logged_again_without_a_count():
    throttle = LogThrottle(period=5.0)
    assert throttle.line('a', 'first', 0.0) == 'first'
    assert throttle.line('a', 'again', 5.0) == 'again'
    assert throttle.line('a', 'held', 6.0) is None
    assert throttle.line('a', 'late', 30.0) == 'late (and 1 more like it in the last 25.0 s, ' \
                                              'not logged)'


def test_a_flood_is_logged_once_per_period_and_every_event_counted():
    throttle = LogThrottle(period=5.0)
    assert throttle.line('oversize /snakes/a', 'a', 100.0) == 'a'
    assert all(throttle.line('oversize /snakes/a', 'a', 100.0 + i * 0.01) is None
               for i in range(1, 300))  # 3 s of a 100 Hz flood: silent
    assert throttle.line('oversize /snakes/b', 'b', 101.0) == 'b'  # its own period
    assert throttle.line('oversize /snakes/a', 'a', 105.0) == \
        'a (and 299 more like it in the last 5.0 s, not logged)'
    assert throttle.total('oversize /snakes/a') == 301 and throttle.total() == 302


def test_a_clock_that_goes_back_lets_the_next_line_through():
    throttle = LogThrottle(period=5.0)
    assert throttle.line('k', 'first', 100.0) == 'first'
    assert throttle.line('k', 'after a jump back', 50.0) == 'after a jump back'
