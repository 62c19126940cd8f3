"""Gathers the per-object messages of one camera frame into one frame, by stamp.

The tracker publishes one ``/snakes/<object>`` message per object per frame and the contact
monitor one ``/contacts`` message, all stamped with the image's stamp. A frame is complete
when every required snake and every required contact of that stamp has arrived. If the
contacts never come (no contact monitor, or it is late), the frame is still released, without
them, as soon as a snake of a newer frame arrives: the supervisor then measures the distances
itself from the polygons.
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


class FrameAssembler:
    def __init__(self, objects: Iterable[str], pairs: Iterable[tuple[str, str]],
                 max_pending: int = 8) -> None:
        self.objects = frozenset(objects)
        self.pairs = frozenset(pair_key(a, b) for a, b in pairs)
        self.max_pending = max_pending
        self._pending: dict[int, Frame] = {}
        self._last_released = -1
        self.released = 0
        self.dropped = 0
        self.stale = 0  # messages older than the last released frame (stamps not advancing?)

    def add_snake(self, name: str, stamp_ns: int, polygon: np.ndarray) -> list[Frame]:
        """A snake of one object; returns the frames this completes (oldest first)."""
        if name not in self.objects:
            return []
        if stamp_ns <= self._last_released:
            self.stale += 1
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
        if stamp_ns <= self._last_released:
            self.stale += 1
            return []
        frame = self._frame(stamp_ns)
        if frame is None:
            return []
        frame.contacts = dict(contacts)
        return self._release([stamp_ns] if self._complete(frame) else [])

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
