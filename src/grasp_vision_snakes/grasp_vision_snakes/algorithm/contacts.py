"""Contact distances between tracked objects, synchronised by image stamp (no ROS here).

The tracker publishes one polygon per object per frame, all with the frame's stamp. A
frame's distances are computed once every object of the configured pairs has either
delivered its polygon for that stamp or moved on to a later stamp (a lost object publishes
nothing for a frame, and each object's polygons arrive in stamp order): so a frame is never
held back by a lost object, and never computed from polygons of different frames.

The pairs are fixed (:class:`ContactMonitor`), or every pair of the objects known so far
(:meth:`ContactMonitor.every_pair`): the contact monitor node discovers objects from the
graph and adds each one when its first polygon arrives (:meth:`~ContactMonitor.add_object`),
and removes one whose topic lost its publishers (:meth:`~ContactMonitor.remove_object`), so
that it holds no frame back.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from itertools import combinations

from grasp_common.collision import outline_distance
from grasp_common.contact_pairs import pair_name, split_pair
from grasp_common.polygons import Points


def parse_pairs(names: Iterable[str], objects: list[str]) -> list[tuple[str, str]]:
    """``["a|b", ...]`` to pairs, checked against ``objects``; empty means all pairs."""
    names = list(names)
    if not names:
        return list(combinations(objects, 2))
    pairs = []
    for name in names:
        parts = split_pair(name)
        if parts is None:
            raise ValueError(f'a pair is "a|b" with two different objects, got {name!r}')
        unknown = [p for p in parts if p not in objects]
        if unknown:
            raise ValueError(f'pair {name!r} names unknown objects {unknown}; objects: {objects}')
        pairs.append((parts[0], parts[1]))
    return pairs


@dataclass(frozen=True)
class Contact:
    pair: str  # "a|b"
    distance: float  # px, 0 when touching or overlapping
    rate: float  # px/s, negative when closing; 0 for the first measurement of a pair


@dataclass(frozen=True)
class ContactFrame:
    stamp_ns: int
    contacts: list[Contact]


class ContactMonitor:
    """Collects polygons by stamp and emits the pairwise distances of complete frames."""

    def __init__(self, pairs: list[tuple[str, str]], max_pending_frames: int = 30, *,
                 every: bool = False,
                 distance: Callable[[Points, Points], float] = outline_distance) -> None:
        """``distance``: how two outlines are measured (the compiled one is the tracker's
        choice: :func:`~grasp_vision_snakes.algorithm.greedy_backend.outline_distance_for`)."""
        if not pairs and not every:
            raise ValueError('a contact monitor needs at least one pair of objects')
        self.pairs = pairs
        self.objects = sorted({name for pair in pairs for name in pair})
        self.max_pending_frames = max_pending_frames
        self.every = every  # the pairs are every pair of ``objects``, which may change
        self._pending: dict[int, dict[str, Points]] = {}
        self._latest: dict[str, int] = {}
        self._previous: dict[str, tuple[int, float]] = {}
        self.dropped_frames = 0
        self.distance = distance

    @classmethod
    def every_pair(cls, objects: Iterable[str] = (),
                   max_pending_frames: int = 30) -> ContactMonitor:
        """A monitor of every pair of ``objects`` (none yet is fine), which
        :meth:`add_object` and :meth:`remove_object` change."""
        monitor = cls([], max_pending_frames, every=True)
        for name in objects:
            monitor.add_object(name)
        return monitor

    def add_object(self, name: str) -> list[tuple[str, str]]:
        """Measure ``name`` against every object known (every-pair monitors only); returns
        the new pairs."""
        if not self.every:
            raise ValueError('the pairs of this monitor are fixed')
        if name in self.objects:
            return []
        self.objects = sorted([*self.objects, name])
        self.pairs = list(combinations(self.objects, 2))
        return [pair for pair in self.pairs if name in pair]

    def remove_object(self, name: str) -> list[ContactFrame]:
        """Stop measuring ``name`` (its publisher is gone: it must not hold frames back);
        returns the frames that this decides."""
        if not self.every:
            raise ValueError('the pairs of this monitor are fixed')
        if name not in self.objects:
            return []
        self.objects = [n for n in self.objects if n != name]
        self.pairs = [pair for pair in self.pairs if name not in pair]
        self._latest.pop(name, None)
        for polygons in self._pending.values():
            polygons.pop(name, None)
        for pair_key in [k for k in self._previous if name in (split_pair(k) or ())]:
            del self._previous[pair_key]
        return self._emit_ready()

    def add(self, name: str, stamp_ns: int, polygon: Points) -> list[ContactFrame]:
        """Add one object's polygon; returns the frames that became complete, oldest first."""
        if name not in self.objects:
            return []
        if stamp_ns < self._latest.get(name, -1):
            return []  # out of order: that frame is already decided for this object
        self._latest[name] = stamp_ns
        self._pending.setdefault(stamp_ns, {})[name] = polygon
        return self._emit_ready()

    def add_frame(self, stamp_ns: int, polygons: dict[str, Points]) -> list[ContactFrame]:
        """Add every polygon of one frame at once (objects missing from it are lost)."""
        for name in self.objects:
            self._latest[name] = max(self._latest.get(name, -1), stamp_ns)
        frame = self._pending.setdefault(stamp_ns, {})
        frame.update({n: p for n, p in polygons.items() if n in self.objects})
        return self._emit_ready()

    def _emit_ready(self) -> list[ContactFrame]:
        frames = []
        for stamp in sorted(self._pending):
            decided = all(self._latest.get(name, -1) >= stamp for name in self.objects)
            overflow = len(self._pending) > self.max_pending_frames
            if not decided and not overflow:
                break
            polygons = self._pending.pop(stamp)
            frame = self._measure(stamp, polygons)
            if frame.contacts:
                frames.append(frame)
            else:
                self.dropped_frames += 1
        return frames

    def _measure(self, stamp_ns: int, polygons: dict[str, Points]) -> ContactFrame:
        contacts = []
        for a, b in self.pairs:
            if a not in polygons or b not in polygons:
                continue
            name = pair_name(a, b)
            distance = self.distance(polygons[a], polygons[b])
            rate = 0.0
            if name in self._previous:
                previous_stamp, previous_distance = self._previous[name]
                dt = (stamp_ns - previous_stamp) * 1e-9
                if dt > 0:
                    rate = (distance - previous_distance) / dt
            self._previous[name] = (stamp_ns, distance)
            contacts.append(Contact(name, distance, rate))
        return ContactFrame(stamp_ns, contacts)
