"""First-order pneumatic model of the nine chambers (one implementation for sim and emulator).

A chamber behind a proportional valve follows its set-point with a first-order lag of time
constant ``tau``, but can never exceed the supply pressure; a vented chamber (exhaust valve
open) loses pressure at a constant ``vent_rate`` until it reaches atmosphere (0 Pa gauge).
The lag is integrated exactly (``exp(-dt / tau)``), so the model is stable for any step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasp_common.chambers import CHAMBER_COUNT


@dataclass
class PneumaticConfig:
    time_constant_s: float = 0.15
    supply_pressure_pa: float = 300_000.0
    vent_rate_pa_per_s: float = 1_000_000.0

    def validate(self) -> None:
        if not self.time_constant_s > 0:
            raise ValueError('time_constant_s must be positive')
        if not self.supply_pressure_pa > 0:
            raise ValueError('supply_pressure_pa must be positive')
        if not self.vent_rate_pa_per_s > 0:
            raise ValueError('vent_rate_pa_per_s must be positive')


class ChamberBank:
    """Pressures (gauge Pa) of ``size`` chambers, advanced by :meth:`step`."""

    def __init__(self, config: PneumaticConfig, size: int = CHAMBER_COUNT) -> None:
        config.validate()
        self.config = config
        self.pressures = np.zeros(size)

    def supply_low(self, setpoints: np.ndarray) -> np.ndarray:
        """Chambers asked for more than the supply can give."""
        return np.asarray(setpoints, dtype=float) > self.config.supply_pressure_pa

    def step(self, setpoints: np.ndarray, vented: np.ndarray | bool, dt: float) -> np.ndarray:
        """Advance ``dt`` seconds; ``vented`` chambers exhaust, the others follow the lag."""
        if dt <= 0:
            return self.pressures.copy()
        config = self.config
        target = np.clip(np.asarray(setpoints, dtype=float), 0.0, config.supply_pressure_pa)
        decay = np.exp(-dt / config.time_constant_s)
        following = target + (self.pressures - target) * decay
        exhausting = np.maximum(self.pressures - config.vent_rate_pa_per_s * dt, 0.0)
        self.pressures = np.where(np.broadcast_to(vented, target.shape), exhausting, following)
        return self.pressures.copy()
