"""``timed``: a function wrapped to record how long each call takes (for the stage benches)."""

from __future__ import annotations

from collections.abc import Callable
import time


def timed(function: Callable, record: list[float]) -> Callable:
    """``function``, appending each call's duration in seconds to ``record`` (raised or not)."""
    def wrapper(*args, **kwargs):
        started = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            record.append(time.perf_counter() - started)
    return wrapper
