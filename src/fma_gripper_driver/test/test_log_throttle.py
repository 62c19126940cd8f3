"""LogThrottle: one line per kind per period, the held-back count in the next line."""

from __future__ import annotations

from fma_gripper_driver.log_throttle import LogThrottle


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


def test_a_quiet_kind_is_logged_again_without_a_count():
    throttle = LogThrottle(period=5.0)
    assert throttle.line('a', 'first', 0.0) == 'first'
    assert throttle.line('a', 'again', 5.0) == 'again'
    assert throttle.line('a', 'held', 6.0) is None
    assert throttle.line('a', 'late', 30.0) == 'late (and 1 more like it in the last 25.0 s, ' \
                                              'not logged)'
