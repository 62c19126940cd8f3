"""The nine FMA chambers and the fingers they belong to, in wire order.

Every ``/fma/command`` and ``/fma/state`` message lists the chambers in this order
(ARCHITECTURE.md); the supervisor's set-points are a vector indexed the same way.
"""

from __future__ import annotations

FINGERS: tuple[str, ...] = ('finger1', 'finger2', 'finger3')
CHAMBER_SUFFIXES: tuple[str, ...] = ('a', 'b', 'c')
CHAMBERS: tuple[str, ...] = tuple(f'{f}_{s}' for f in FINGERS for s in CHAMBER_SUFFIXES)
CHAMBER_INDEX: dict[str, int] = {name: i for i, name in enumerate(CHAMBERS)}


def chambers_of(finger: str) -> tuple[str, ...]:
    """The three chambers of one finger (``finger1`` -> ``finger1_a, finger1_b, finger1_c``)."""
    if finger not in FINGERS:
        raise ValueError(f'unknown finger {finger!r}; fingers are {", ".join(FINGERS)}')
    return tuple(f'{finger}_{s}' for s in CHAMBER_SUFFIXES)


def finger_of(chamber: str) -> str:
    """The finger a chamber belongs to (``finger2_b`` -> ``finger2``)."""
    if chamber not in CHAMBER_INDEX:
        raise ValueError(f'unknown chamber {chamber!r}; chambers are {", ".join(CHAMBERS)}')
    return chamber.rsplit('_', 1)[0]
