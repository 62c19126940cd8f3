"""Clamp, rate limit and command timeout (pure)."""

from __future__ import annotations

import numpy as np
import pytest

from fma_gripper_driver.safety import CommandTimeout, RateLimiter, clamp_setpoints


def test_clamp_counts_what_it_changed():
    values = np.array([-5.0, 0.0, 100.0, 300_000.0, 250_000.0, 1.0, 2.0, 3.0, 4.0])
    clipped, outside = clamp_setpoints(values, 250_000.0)
    assert clipped.tolist() == [0.0, 0.0, 100.0, 250_000.0, 250_000.0, 1.0, 2.0, 3.0, 4.0]
    assert outside == 2


def test_rate_limiter_limits_rise_and_fall_and_vent_is_immediate():
    limiter = RateLimiter(100_000.0)
    target = np.full(9, 50_000.0)
    assert limiter.step(target, 0.1)[0] == pytest.approx(10_000.0)
    assert limiter.step(target, 0.1)[0] == pytest.approx(20_000.0)
    assert limiter.limiting(target)
    for _ in range(10):
        limiter.step(target, 0.1)
    assert limiter.output[0] == pytest.approx(50_000.0)
    assert not limiter.limiting(target)
    assert limiter.step(np.zeros(9), 0.1)[0] == pytest.approx(40_000.0)
    limiter.reset(0.0)
    assert not limiter.output.any()
    with pytest.raises(ValueError):
        RateLimiter(0.0)


def test_rate_limiter_ignores_negative_time():
    limiter = RateLimiter(1000.0)
    assert not limiter.step(np.full(9, 5.0), -1.0).any()


def test_command_timeout_fires_only_with_a_pending_command():
    timeout = CommandTimeout(1.0)
    assert not timeout.expired(100.0)
    timeout.feed(10.0)
    assert not timeout.expired(11.0)
    assert timeout.expired(11.01)
    assert timeout.age(12.0) == pytest.approx(2.0)
    timeout.clear()
    assert not timeout.expired(50.0)
    assert timeout.age(50.0) is None
