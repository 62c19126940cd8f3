"""The driver's safety layer: clamp, rate limit, command timeout.

The board clamps too (it answers RANGE), but the driver must never rely on the board: every
set-point that leaves the driver has been clamped to ``[0, max]`` and rate limited here.
"""

from __future__ import annotations

import numpy as np

from grasp_common.chambers import CHAMBER_COUNT


def clamp_setpoints(values: np.ndarray, max_pa: float) -> tuple[np.ndarray, int]:
    """Clip to ``[0, max_pa]``; return the clipped values and how many were outside."""
    values = np.asarray(values, dtype=float)
    clipped = np.clip(values, 0.0, max_pa)
    return clipped, int(np.count_nonzero(clipped != values))


class RateLimiter:
    """Moves an output towards its target by at most ``max_rate`` Pa/s, in both directions.

    Venting is not rate limited: :meth:`reset` jumps the output at once.
    """

    def __init__(self, max_rate_pa_per_s: float, size: int = CHAMBER_COUNT) -> None:
        if max_rate_pa_per_s <= 0:
            raise ValueError('max_rate_pa_per_s must be positive')
        self.max_rate_pa_per_s = float(max_rate_pa_per_s)
        self.output = np.zeros(size)

    def reset(self, value: float | np.ndarray = 0.0) -> None:
        self.output = np.broadcast_to(np.asarray(value, dtype=float), self.output.shape).copy()

    def step(self, target: np.ndarray, dt: float) -> np.ndarray:
        """Advance ``dt`` seconds towards ``target``; return the new output."""
        max_step = self.max_rate_pa_per_s * max(dt, 0.0)
        delta = np.clip(np.asarray(target, dtype=float) - self.output, -max_step, max_step)
        self.output = self.output + delta
        return self.output.copy()

    def limiting(self, target: np.ndarray) -> bool:
        """Whether the output is still short of ``target`` (the limit is active)."""
        return bool(np.any(np.abs(np.asarray(target) - self.output) > 1e-9))


class CommandTimeout:
    """Notices when no command has arrived for ``timeout`` seconds."""

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = float(timeout_s)
        self.last_command: float | None = None

    def feed(self, now: float) -> None:
        self.last_command = now

    def clear(self) -> None:
        """Forget the last command (after a vent nothing is pending)."""
        self.last_command = None

    def expired(self, now: float) -> bool:
        """A command is pending and it is older than the timeout."""
        return self.last_command is not None and now - self.last_command > self.timeout_s

    def age(self, now: float) -> float | None:
        return None if self.last_command is None else now - self.last_command
