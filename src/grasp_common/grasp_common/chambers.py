"""The nine chambers of the FMA gripper and the fingers they belong to, in wire order.

Every ``/fma/command`` and ``/fma/state`` message, every valve-board protocol and the
supervisor's set-point vectors list the chambers in this order (docs/architecture.md):
``finger1_a, finger1_b, finger1_c, finger2_a, ..., finger3_c``.
"""

from __future__ import annotations

FINGER_NAMES: tuple[str, ...] = ('finger1', 'finger2', 'finger3')
CHAMBER_SUFFIXES: tuple[str, ...] = ('a', 'b', 'c')
FINGER_COUNT = len(FINGER_NAMES)
CHAMBERS_PER_FINGER = len(CHAMBER_SUFFIXES)
CHAMBER_NAMES: tuple[str, ...] = tuple(
    f'{finger}_{suffix}' for finger in FINGER_NAMES for suffix in CHAMBER_SUFFIXES)
CHAMBER_COUNT = len(CHAMBER_NAMES)
CHAMBER_INDEX: dict[str, int] = {name: i for i, name in enumerate(CHAMBER_NAMES)}


def chambers_of(finger: str) -> tuple[str, ...]:
    """The three chambers of one finger (``finger1`` -> ``finger1_a, finger1_b, finger1_c``)."""
    if finger not in FINGER_NAMES:
        raise ValueError(f'unknown finger {finger!r}; fingers are {", ".join(FINGER_NAMES)}')
    return tuple(f'{finger}_{suffix}' for suffix in CHAMBER_SUFFIXES)


def finger_of(chamber: str) -> str:
    """The finger a chamber belongs to (``finger2_b`` -> ``finger2``)."""
    if chamber not in CHAMBER_INDEX:
        raise ValueError(f'unknown chamber {chamber!r}; chambers are {", ".join(CHAMBER_NAMES)}')
    return chamber.rsplit('_', 1)[0]
