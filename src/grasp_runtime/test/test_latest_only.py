"""LatestOnly: the newest item is handled beside the caller, older waiting ones are skipped."""

from __future__ import annotations

import threading
import time

from grasp_runtime.latest_only import LatestOnly


def test_items_are_handled_on_another_thread():
    seen: list[tuple[int, str]] = []
    done = threading.Event()

    def handle(item: int) -> None:
        seen.append((item, threading.current_thread().name))
        done.set()

    worker = LatestOnly(handle, 'debug-image')
    try:
        worker.submit(1)
        assert done.wait(5.0)
        assert seen == [(1, 'debug-image')] and worker.handled == 1
    finally:
        worker.close()


def test_a_slow_handler_skips_to_the_newest_item_and_never_blocks_the_caller():
    release = threading.Event()
    seen: list[int] = []

    def handle(item: int) -> None:
        release.wait(5.0)
        seen.append(item)

    worker = LatestOnly(handle, 'slow')
    try:
        worker.submit(0)  # taken at once, then blocked in handle
        time.sleep(0.1)
        started = time.monotonic()
        for item in range(1, 6):
            worker.submit(item)
        assert time.monotonic() - started < 0.5  # the caller never waits for the handler
        release.set()
        deadline = time.monotonic() + 5.0
        while len(seen) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert seen == [0, 5] and worker.skipped == 4
    finally:
        worker.close()


def test_an_error_is_reported_and_the_worker_goes_on():
    errors: list[BaseException] = []
    seen: list[int] = []
    done = threading.Event()

    def handle(item: int) -> None:
        if item == 1:
            raise ValueError('cannot draw')
        seen.append(item)
        done.set()

    worker = LatestOnly(handle, 'faulty', on_error=errors.append)
    try:
        worker.submit(1)
        time.sleep(0.2)
        worker.submit(2)
        assert done.wait(5.0)
        assert seen == [2] and [str(e) for e in errors] == ['cannot draw']
    finally:
        worker.close()


def test_close_joins_and_later_items_are_ignored():
    worker = LatestOnly(lambda item: None, 'closing')
    worker.close()
    assert not worker._thread.is_alive()
    worker.submit(1)  # ignored, no error
    assert worker.handled == 0
