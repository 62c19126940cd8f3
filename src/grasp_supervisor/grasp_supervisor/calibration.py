"""Which chambers move a finger towards its target: learnt from the image, not assumed.

The paper drove its fingers uncalibrated. Here each chamber is pulsed briefly and the
finger snake's centroid motion, divided by the pressure that caused it, gives that chamber's
image-space gain (px/Pa, a 2-vector). The chambers worth inflating for a target are those
whose combined gain points towards the target (cosine above ``min_alignment``) fast enough to
be seen (``min_motion_px`` at the pulse pressure); otherwise the configured chamber map is the
fallback.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np


def chamber_gain(displacement_px: np.ndarray, pressure_pa: float) -> np.ndarray:
    """Image motion per pascal of one pulse (px/Pa)."""
    if not pressure_pa > 0:
        raise ValueError(f'a pulse needs a positive pressure, got {pressure_pa}')
    return np.asarray(displacement_px, dtype=float) / float(pressure_pa)


@dataclass(frozen=True)
class ChamberChoice:
    """The chambers chosen to move ``finger`` towards ``target``, and why."""

    finger: str
    target: str
    chambers: tuple[str, ...]
    source: str  # 'calibrated', 'fallback' (calibration inconclusive) or 'configured'
    alignment: Mapping[str, float] = field(default_factory=dict)  # cosine per chamber
    motion_px: Mapping[str, float] = field(default_factory=dict)  # at the pulse pressure

    def describe(self) -> str:
        how = {'fallback': 'fallback: calibration inconclusive'}.get(self.source, self.source)
        details = ', '.join(
            f'{c}: {self.motion_px[c]:.1f} px cos {self.alignment[c]:+.2f}'
            for c in self.alignment
        )
        tail = f' [{details}]' if details else ''
        return f'{self.finger}→{self.target}: {", ".join(self.chambers)} ({how}){tail}'


def choose_chambers(
    finger: str,
    target: str,
    gains: Mapping[str, np.ndarray],
    direction: np.ndarray,
    pulse_pa: float,
    min_motion_px: float,
    min_alignment: float,
    fallback: tuple[str, ...],
) -> ChamberChoice:
    """The set of ``finger``'s chambers whose combined motion best points along ``direction``.

    ``gains`` holds the px/Pa gain of each pulsed chamber of this finger; ``direction`` is
    the unit vector from the finger towards the target. Chambers inflated together move the
    finger (for small motions) by the sum of their gains, so every non-empty subset is scored
    by the cosine between its summed gain and ``direction``: with three chambers at 120°, two
    of them together often point where neither does alone. A subset qualifies when the pulse
    pressure would move the finger at least ``min_motion_px`` that way and its cosine is at
    least ``min_alignment``, and every chamber of it moves the finger towards the target on
    its own (a chamber pulling away may straighten the sum by cancelling a sideways part, but
    it works against the grasp: its pressure pushes the object off); the best cosine wins
    (then the faster approach). Falls back to ``fallback`` when the direction is unknown or
    nothing qualifies.
    """
    direction = np.asarray(direction, dtype=float)
    norm = float(np.linalg.norm(direction))
    unit = direction / norm if norm > 0 else direction
    alignment = {c: _cosine(np.asarray(g, dtype=float), unit) for c, g in gains.items()}
    motion = {c: float(np.linalg.norm(g)) * pulse_pa for c, g in gains.items()}
    best: tuple[float, float, tuple[str, ...]] | None = None
    names = list(gains)
    for size in range(1, len(names) + 1):
        for subset in combinations(names, size):
            if any(alignment[c] <= 0.0 for c in subset):
                continue
            total = np.sum([np.asarray(gains[c], dtype=float) for c in subset], axis=0)
            cosine = _cosine(total, unit)
            towards = float(total @ unit) * pulse_pa if norm > 0 else 0.0
            if towards < min_motion_px or towards <= 0 or cosine < min_alignment:
                continue
            key = (round(cosine, 3), towards, subset)
            if best is None or key[:2] > best[:2]:
                best = key
    if best is None:
        return ChamberChoice(finger, target, tuple(fallback), 'fallback', alignment, motion)
    return ChamberChoice(finger, target, best[2], 'calibrated', alignment, motion)


def _cosine(vector: np.ndarray, unit: np.ndarray) -> float:
    magnitude = float(np.linalg.norm(vector))
    if magnitude == 0 or not np.any(unit):
        return 0.0
    return float(vector @ unit) / magnitude
