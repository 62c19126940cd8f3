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
