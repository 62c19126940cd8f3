"""A worker thread that handles only the newest item handed to it: work the loop must not wait for.

The tracker's debug image (the frame with the snakes drawn, 900 KB at 640×480) took a few
milliseconds to draw and publish inside the image callback, where the next frame waited for
it. Handed to a :class:`LatestOnly` worker instead, it is drawn beside the loop (OpenCV and the
copies release the GIL); when frames come faster than it draws, the ones it did not get to are
skipped (counted), never queued. No ROS here.
"""

from __future__ import annotations

from collections.abc import Callable
import threading
from typing import Generic, TypeVar

Item = TypeVar('Item')


class LatestOnly(Generic[Item]):
    """``handle(item)`` on a thread of its own for the newest :meth:`submit`-ted item.

    ``on_error(exception)`` hears of an exception ``handle`` raised (the worker goes on).
    """

    def __init__(self, handle: Callable[[Item], None], name: str,
                 on_error: Callable[[BaseException], None] | None = None) -> None:
        self._handle = handle
        self._on_error = on_error
        self._condition = threading.Condition()
        self._pending: Item | None = None
        self._has_pending = False
        self._closed = False
        self.handled = 0
        self.skipped = 0  # items replaced by a newer one before the worker got to them
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, item: Item) -> None:
        """Hand ``item`` over; an item still waiting is replaced (and counted skipped)."""
        with self._condition:
            if self._closed:
                return
            if self._has_pending:
                self.skipped += 1
            self._pending, self._has_pending = item, True
            self._condition.notify()

    def close(self, timeout: float = 2.0) -> None:
        """Stop after the item being handled (a waiting one is dropped); join the thread."""
        with self._condition:
            self._closed = True
            self._pending, self._has_pending = None, False
            self._condition.notify()
        self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._condition:
                while not self._has_pending and not self._closed:
                    self._condition.wait()
                if self._closed:
                    return
                item, self._pending, self._has_pending = self._pending, None, False
            try:
                self._handle(item)  # type: ignore[arg-type]
                self.handled += 1
            except Exception as error:  # reported, never the end of the worker
                if self._on_error is not None:
                    self._on_error(error)
