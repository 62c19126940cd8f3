"""The validation of a pressure command against the nine chambers of the FMA gripper.

Every protocol puts the chambers in the order of :mod:`grasp_common.chambers`; a ROS command
names them, so a command is validated here once and turned into a vector in wire order.
"""

from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np

from grasp_common.chambers import CHAMBER_INDEX, CHAMBER_NAMES


class CommandError(ValueError):
    """A command that cannot be applied; the message says what is wrong with it.

    ``kind`` names the rule it breaks (``unknown name``, ``not finite``, ...), the same for
    every command that breaks it whatever the names and values: the driver throttles its log
    lines per kind.
    """

    def __init__(self, message: str, kind: str) -> None:
        super().__init__(message)
        self.kind = kind


def chamber_index(name: str) -> int:
    """Wire position of a chamber; raises :class:`CommandError` for an unknown name."""
    try:
        return CHAMBER_INDEX[name]
    except KeyError:
        raise CommandError(
            f'unknown chamber name {name!r} (expected some of {", ".join(CHAMBER_NAMES)})',
            'unknown name') from None


def validate_command(
    names: Sequence[str], values: Sequence[float]
) -> tuple[np.ndarray, np.ndarray]:
    """Check a named pressure command; return ``(indices, values)`` in the order given.

    A command may name any subset of the chambers (the others keep their set-point), but
    every name must be known and appear once, there must be exactly one finite value per
    name, and at least one name. Range is not checked here: clamping is the safety layer's.
    """
    names = list(names)
    values = list(values)
    if not names:
        raise CommandError(
            'command names no chamber: set name to chamber names and effort to pressures in Pa',
            'no names')
    if len(values) != len(names):
        raise CommandError(
            f'command has {len(names)} names but {len(values)} effort values '
            '(effort holds one pressure in Pa per name)', 'length mismatch')
    seen: set[str] = set()
    indices = np.empty(len(names), dtype=np.intp)
    for i, name in enumerate(names):
        if name in seen:
            raise CommandError(f'chamber {name!r} appears more than once in the command',
                               'repeated name')
        seen.add(name)
        indices[i] = chamber_index(name)
    pressures = np.empty(len(values), dtype=float)
    for i, value in enumerate(values):
        try:
            pressure = float(value)
        except (TypeError, ValueError):
            raise CommandError(f'pressure for {names[i]!r} is not a number: {value!r}',
                               'not a number') from None
        if not math.isfinite(pressure):
            raise CommandError(f'pressure for {names[i]!r} is {pressure} (must be finite)',
                               'not finite')
        pressures[i] = pressure
    return indices, pressures


def apply_command(
    current: np.ndarray, names: Sequence[str], values: Sequence[float]
) -> np.ndarray:
    """A new set-point vector: ``current`` with the named chambers replaced (validated)."""
    indices, pressures = validate_command(names, values)
    updated = np.array(current, dtype=float, copy=True)
    updated[indices] = pressures
    return updated
