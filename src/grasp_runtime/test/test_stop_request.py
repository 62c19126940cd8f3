"""StopRequest: a stop signal recorded, not raised, and the handlers before restored."""

from __future__ import annotations

import os
import signal

import pytest

from grasp_runtime import StopRequest, StopRequestedError


def test_a_signal_is_recorded_instead_of_raised_and_the_first_one_counts():
    with StopRequest() as stop:
        assert not stop.requested
        stop.raise_if_requested()  # nothing yet
        os.kill(os.getpid(), signal.SIGTERM)
        os.kill(os.getpid(), signal.SIGINT)  # would be a KeyboardInterrupt without StopRequest
        assert stop.requested and stop.signal_name == 'SIGTERM'
        with pytest.raises(StopRequestedError, match='SIGTERM'):
            stop.raise_if_requested()


def test_the_handlers_before_are_restored_on_exit():
    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    with StopRequest():
        assert signal.getsignal(signal.SIGINT) is not before[signal.SIGINT]
    assert {sig: signal.getsignal(sig) for sig in before} == before
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)


def test_later_signals_are_counted_and_ignored():
    with StopRequest() as stop:
        for sig in (signal.SIGINT, signal.SIGINT, signal.SIGTERM):
            os.kill(os.getpid(), sig)
        assert (stop.signal_name, stop.count) == ('SIGINT', 3)


def test_a_process_that_is_stopping_keeps_ignoring_signals_until_it_exits():
    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with StopRequest(keep_after_stop=True):
            pass  # no stop asked for: the handlers come back
        assert {sig: signal.getsignal(sig) for sig in before} == before
        with StopRequest(keep_after_stop=True):
            os.kill(os.getpid(), signal.SIGTERM)
        # SIG_IGN, not the Python handler, which Python's finalisation would reset to SIG_DFL
        assert {sig: signal.getsignal(sig) for sig in before} == dict.fromkeys(
            before, signal.SIG_IGN)
        os.kill(os.getpid(), signal.SIGINT)  # ignored
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)
