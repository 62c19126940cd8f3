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
    # children of the process start normal ones (SCHED_RESET_ON_FORK)
    assert all(c[1:] == (os.SCHED_FIFO | priority.RESET_ON_FORK, 20) for c in calls)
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


def test_the_parameters_are_bounded_and_read_only_and_real_time_is_opt_in():
    niceness, realtime = priority.priority_specs(-10)
    assert (niceness.name, niceness.default, niceness.low, niceness.high, niceness.read_only) \
        == ('niceness', -10, -20, 19, True)
    assert (realtime.name, realtime.default, realtime.low, realtime.high, realtime.read_only) \
        == ('realtime_priority', 0, 0, 99, True)


@pytest.fixture
def niceness(monkeypatch):
    """os.setpriority recorded; ``state['refuse']`` an errno to fail with."""
    calls: list[tuple[int, int, int]] = []
    state: dict = {'refuse': None}

    def set_priority(which: int, tid: int, value: int) -> None:
        if state['refuse'] is not None:
            raise OSError(state['refuse'], os.strerror(state['refuse']))
        calls.append((which, tid, value))

    monkeypatch.setattr(priority.os, 'setpriority', set_priority)
    policies: list[tuple[int, int]] = []
    monkeypatch.setattr(priority.os, 'sched_setscheduler',
                        lambda tid, policy, param: policies.append((tid, policy)))
    state['policies'] = policies
    return calls, state


def test_every_thread_gets_the_niceness(niceness):
    calls, state = niceness
    threads = priority.process_threads()
    result = priority.request_niceness(-10)
    assert result.granted and result.threads == len(threads)
    assert calls == [(os.PRIO_PROCESS, tid, -10) for tid in threads]
    # children of the process start at niceness 0 (SCHED_RESET_ON_FORK)
    assert state['policies'] == [(tid, os.SCHED_OTHER | priority.RESET_ON_FORK)
                                 for tid in threads]
    assert priority.request_niceness(0).asked == 0 and len(calls) == len(threads)
    with pytest.raises(ValueError, match='-20 to 19'):
        priority.request_niceness(-21)


def test_a_refused_niceness_says_how_to_allow_it(niceness):
    import errno

    _, state = niceness
    state['refuse'] = errno.EACCES
    result = priority.request_niceness(-15)
    assert not result.granted and 'cannot run at niceness -15' in result.message
    assert 'limits.conf' in result.message and 'niceness 0' in result.message


def test_the_processes_a_raised_process_starts_are_normal_ones():
    """Real kernel calls, in a process of their own: after request_niceness and
    request_realtime, a child starts under SCHED_OTHER at niceness 0 (SCHED_RESET_ON_FORK)."""
    import subprocess
    import sys

    program = '''
import os, subprocess, sys
from grasp_runtime import priority
nice = priority.request_niceness(-5)
fifo = priority.request_realtime(1)
if not (nice.granted and fifo.granted):
    print('not allowed'); raise SystemExit(0)
assert os.sched_getscheduler(0) & ~priority.RESET_ON_FORK == os.SCHED_FIFO
assert os.getpriority(os.PRIO_PROCESS, 0) == -5
child = subprocess.run([sys.executable, '-c', 'import os; print(os.sched_getscheduler(0) '
                        '== os.SCHED_OTHER, os.getpriority(os.PRIO_PROCESS, 0))'],
                       capture_output=True, text=True, check=True)
print(child.stdout.strip())
'''
    done = subprocess.run([sys.executable, '-c', program], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    if done.stdout.strip() == 'not allowed':
        pytest.skip('this user may not raise a priority (no CAP_SYS_NICE)')
    assert done.stdout.strip() == 'True 0'
