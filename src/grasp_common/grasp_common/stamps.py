"""Header stamps (``builtin_interfaces/Time``: ``sec``, ``nanosec``) to integer nanoseconds
and back, without rclpy: the same arithmetic for nodes, offline tools and bag readers.

Integers all the way: a float of seconds since 1970 keeps only about 0.2 µs, and the
workspace compares stamps for equality (the frames of one camera image share one stamp).
"""

from __future__ import annotations

from typing import Protocol

NS_PER_S = 1_000_000_000


class Stamp(Protocol):
    sec: int
    nanosec: int


def stamp_to_ns(stamp: Stamp) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time`` (any object with ``sec``, ``nanosec``)."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_sec_nanosec(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a time in nanoseconds: what a ``Time`` message holds."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return sec, nanosec


def set_stamp(stamp: Stamp, ns: int) -> None:
    """Write ``ns`` into an existing ``Time`` message (e.g. ``header.stamp``) in place."""
    stamp.sec, stamp.nanosec = ns_to_sec_nanosec(ns)
