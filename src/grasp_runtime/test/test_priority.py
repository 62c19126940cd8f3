"""The loop's processes ask for SCHED_FIFO; refused, they say why and run on (no ROS).

The kernel calls are replaced: a test must not turn the test process real-time.
"""

from __future__ import annotations

import os

import pytest

from grasp_runtime import priority


@pytest.fixture
def scheduler(monkeypatch):
    """os.sched_setscheduler recorded; ``state['refuse']`` an errno to fail with."""
    calls: list[tuple[int, int, int]] = []
    state: dict = {'refuse': None}

    def set_scheduler(tid: int, policy: int, param) -> None:
        if state['refuse'] is not None:
            raise OSError(state['refuse'], os.strerror(state['refuse']))
        calls.append((tid, policy, param.sched_priority))

    monkeypatch.setattr(priority.os, 'sched_setscheduler', set_scheduler)
    return calls, state


def test_every_thread_of_the_process_gets_the_priority(scheduler):
    calls, _ = scheduler
    threads = priority.process_threads()
    assert os.getpid() in threads
    result = priority.request_realtime(20)
    assert result.granted and result.threads == len(threads) == len(calls)
    assert {c[0] for c in calls} == set(threads)
    assert all(c[1:] == (os.SCHED_FIFO, 20) for c in calls)
    assert 'SCHED_FIFO priority 20' in result.message


def test_a_refusal_is_reported_with_how_to_allow_it_and_nothing_is_raised(scheduler):
    import errno

    _, state = scheduler
    state['refuse'] = errno.EPERM
    result = priority.request_realtime(30)
    assert not result.granted and result.asked == 30
    assert 'cannot run under SCHED_FIFO priority 30' in result.message
    assert 'normal priority' in result.message and 'realtime_priority 0' in result.message


def test_zero_asks_for_nothing_and_out_of_range_is_an_error(scheduler):
    calls, _ = scheduler
    result = priority.request_realtime(0)
    assert not result.granted and result.asked == 0 and not calls
    with pytest.raises(ValueError, match='0 \\(none\\) or 1-99'):
        priority.request_realtime(100)


def test_the_parameter_is_bounded_and_read_only():
    spec = priority.realtime_priority_spec(20)
    assert (spec.name, spec.default, spec.low, spec.high, spec.read_only) == \
        ('realtime_priority', 20, 0, 99, True)
