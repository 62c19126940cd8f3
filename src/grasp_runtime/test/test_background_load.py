"""Busy-loop processes: they load a core, end by themselves, and are stopped on request."""

from __future__ import annotations

import time

import pytest

from grasp_runtime.background_load import start_busy_loops, stop_busy_loops


def test_a_busy_loop_uses_a_core_and_ends_by_itself(tmp_path):
    children = start_busy_loops(1, 1.5, tmp_path)
    try:
        time.sleep(1.0)
        assert children[0].running()
        assert children[0].cpu_seconds() > 0.2  # busy, not sleeping (a shared machine)
        deadline = time.monotonic() + 10.0
        while children[0].running() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not children[0].running() and children[0].returncode() == 0
    finally:
        stop_busy_loops(children)


def test_stopping_ends_them_early(tmp_path):
    children = start_busy_loops(2, 60.0, tmp_path)
    started = time.monotonic()
    stop_busy_loops(children)
    assert not any(c.running() for c in children)
    assert time.monotonic() - started < 5.0


def test_bad_counts_are_refused(tmp_path):
    with pytest.raises(ValueError, match='0 or more'):
        start_busy_loops(-1, 1.0, tmp_path)
    with pytest.raises(ValueError, match='positive'):
        start_busy_loops(1, 0.0, tmp_path)


def _run(program: str) -> str:
    """``program`` in a python process of its own (its priority must not become this one's)."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, '-c', program], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_a_busy_loop_is_a_normal_process_whatever_its_parent_runs_at(tmp_path):
    # The parent raises itself by hand, without SCHED_RESET_ON_FORK (as any program could):
    # the busy loop still runs under SCHED_OTHER at niceness 0.
    out = _run(f'''
import os, time
from pathlib import Path
from grasp_runtime.background_load import start_busy_loops, stop_busy_loops
try:
    os.setpriority(os.PRIO_PROCESS, 0, -5)
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
except OSError:
    print('not allowed'); raise SystemExit(0)
children = start_busy_loops(1, 10.0, Path({str(tmp_path)!r}))
os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))  # this one: back to normal
try:
    time.sleep(1.0)
    pid = children[0].pid
    print(os.sched_getscheduler(pid) == os.SCHED_OTHER, os.getpriority(os.PRIO_PROCESS, pid))
finally:
    stop_busy_loops(children)
''')
    if out == 'not allowed':
        pytest.skip('this user may not raise a priority (no CAP_SYS_NICE)')
    assert out == 'True 0'
