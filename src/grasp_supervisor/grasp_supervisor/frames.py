"""Gathers the per-object messages of one camera frame into one frame, by stamp.

The tracker publishes one ``/snakes/<object>`` message per object per frame and the contact
monitor one ``/contacts`` message, all stamped with the image's stamp. A frame is complete
when every required snake and every required contact of that stamp has arrived. If the
contacts never come (no contact monitor, or it is late), the frame is still released, without
them, as soon as a snake of a newer frame arrives: the supervisor then measures the distances
itself from the polygons.

A message of a frame already released (contacts that come after the next frame's first
snake) or dropped is *late*: counted, ignored, harmless. A message whose stamp does not advance
past the newest its own source (one snake topic, or the contacts) has sent is *stale*; each
source's run of consecutive stale messages is counted, and any advancing message of that
source ends its run. A source stuck on one stamp, or whose clock jumped back, keeps a growing
run (:meth:`FrameAssembler.stuck`), however well the other sources advance.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from grasp_common.contact_pairs import pair_key
from grasp_supervisor.observation import Contact


@dataclass
class Frame:
    stamp_ns: int
    snakes: dict[str, np.ndarray] = field(default_factory=dict)
    contacts: dict[frozenset[str], Contact] | None = None


#: The source of the ``/contacts`` messages; a snake's source is its object's name, which
#: never holds a '/'.
CONTACTS = '/contacts'


class FrameAssembler:
    def __init__(self, objects: Iterable[str], pairs: Iterable[tuple[str, str]],
                 max_pending: int = 8, stuck_after: int = 5) -> None:
        self.objects = frozenset(objects)
        self.pairs = frozenset(pair_key(a, b) for a, b in pairs)
        self.max_pending = max_pending
        self.stuck_after = stuck_after
        self._pending: dict[int, Frame] = {}
        self._last_released = -1
        self._newest: dict[str, int] = {}  # by source: the newest stamp it has sent
        self._stale_runs: dict[str, int] = {}  # by source: consecutive non-advancing messages
        self.released = 0
        self.dropped = 0
        self.late = 0  # messages of a frame already released or dropped (harmless)

    @property
    def stale(self) -> int:
        """The longest current run of one source's messages whose stamps did not advance."""
        return max(self._stale_runs.values(), default=0)

    def stale_run(self, source: str) -> int:
        """Consecutive messages of ``source`` (an object, or :data:`CONTACTS`) that did not
        advance its stamp; 0 once one does."""
        return self._stale_runs.get(source, 0)

    def stuck(self) -> list[str]:
        """The sources whose stamps have not advanced for ``stuck_after`` messages in a row."""
        return sorted(s for s, run in self._stale_runs.items() if run >= self.stuck_after)

    def newest_stamp(self, source: str) -> int | None:
        return self._newest.get(source)

    def add_snake(self, name: str, stamp_ns: int, polygon: np.ndarray) -> list[Frame]:
        """A snake of one object; returns the frames this completes (oldest first)."""
        if name not in self.objects or not self._accept(name, stamp_ns):
            return []
        frame = self._frame(stamp_ns)
        if frame is None:
            return []
        frame.snakes[name] = polygon
        # a newer snake means the tracker has moved on: older frames wait no longer
        ready = [s for s, f in self._pending.items()
                 if s < stamp_ns and self._has_snakes(f)]
        if self._complete(self._pending[stamp_ns]):
            ready.append(stamp_ns)
        return self._release(ready)

    def add_contacts(self, stamp_ns: int,
                     contacts: Mapping[frozenset[str], Contact]) -> list[Frame]:
        """One ``/contacts`` message; returns the frames this completes."""
        if not self._accept(CONTACTS, stamp_ns):
            return []
        frame = self._frame(stamp_ns)
        if frame is None:
            return []
        frame.contacts = dict(contacts)
        return self._release([stamp_ns] if self._complete(frame) else [])

    def _accept(self, source: str, stamp_ns: int) -> bool:
        """Count the message as advancing, stale or late; True if it may join a frame."""
        newest = self._newest.get(source)
        if newest is not None and stamp_ns <= newest:
            self._stale_runs[source] = self._stale_runs.get(source, 0) + 1
            return False
        self._newest[source] = stamp_ns
        self._stale_runs[source] = 0
        if stamp_ns <= self._last_released:
            self.late += 1
            return False
        return True

    def _frame(self, stamp_ns: int) -> Frame | None:
        """The pending frame of ``stamp_ns``, new if need be; None when it is older than
        every frame kept and there is no room (it would be dropped at once)."""
        if stamp_ns not in self._pending:
            if len(self._pending) >= self.max_pending and stamp_ns < min(self._pending):
                self.dropped += 1
                return None
            self._pending[stamp_ns] = Frame(stamp_ns)
            while len(self._pending) > self.max_pending:
                del self._pending[min(self._pending)]
                self.dropped += 1
        return self._pending[stamp_ns]

    def _has_snakes(self, frame: Frame) -> bool:
        return self.objects <= frame.snakes.keys()

    def _complete(self, frame: Frame) -> bool:
        if not self._has_snakes(frame):
            return False
        if not self.pairs:
            return True
        return frame.contacts is not None and self.pairs <= frame.contacts.keys()

    def _release(self, stamps: list[int]) -> list[Frame]:
        """Release the newest ready frame; older pending frames are superseded and dropped."""
        if not stamps:
            return []
        newest = max(stamps)
        frame = self._pending.pop(newest)
        for stamp in [s for s in self._pending if s < newest]:
            del self._pending[stamp]
            self.dropped += 1
        self._last_released = newest
        self.released += 1
        return [frame]
