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
