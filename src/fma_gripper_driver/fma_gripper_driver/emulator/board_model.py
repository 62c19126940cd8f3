"""What a valve board does, independent of its wire protocol.

Used by the ``sim`` backend in-process and by ``fake_valve_board`` behind the serial and CAN
front-ends, so both behave the same: chambers follow the pneumatic model, the board vents
everything when its watchdog has not been fed for 500 ms or when any chamber exceeds the
over-pressure limit, and both trips latch until the host sends new set-points.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import threading

import numpy as np

from fma_gripper_driver.pneumatics import ChamberBank, PneumaticConfig
from fma_gripper_driver.protocol.flags import (
    FLAG_OVER_PRESSURE,
    FLAG_SUPPLY_LOW,
    FLAG_WATCHDOG_VENTED,
)
from fma_gripper_driver.protocol.serial import BOARD_MS_MODULO
from grasp_common.chambers import CHAMBER_COUNT

DEFAULT_FIRMWARE = 'fma-emu-1.0'


@dataclass
class BoardConfig:
    pneumatics: PneumaticConfig = field(default_factory=PneumaticConfig)
    max_setpoint_pa: int = 250_000  # set-points above are refused (serial RANGE) or clamped (CAN)
    over_pressure_pa: float = 275_000.0  # any chamber above: vent everything
    watchdog_s: float = 0.5
    firmware: str = DEFAULT_FIRMWARE

    def validate(self) -> None:
        self.pneumatics.validate()
        if self.max_setpoint_pa <= 0:
            raise ValueError('max_setpoint_pa must be positive')
        if self.over_pressure_pa <= 0:
            raise ValueError('over_pressure_pa must be positive')
        if self.watchdog_s <= 0:
            raise ValueError('watchdog_s must be positive')


class BoardCore:
    """Set-points, chamber pressures, watchdog and over-pressure trip of one board.

    Time is passed in explicitly (seconds, any monotonic clock), so tests can step it.
    Thread-safe: front-ends and readers may call from different threads.
    """

    def __init__(self, config: BoardConfig, now: float) -> None:
        config.validate()
        self.config = config
        self._lock = threading.RLock()
        self._bank = ChamberBank(config.pneumatics)
        self._start = now
        self._time = now
        self._last_fed = now
        self.setpoints = np.zeros(CHAMBER_COUNT)
        self.vented = True  # a board powers up with its exhaust valves open
        self.watchdog_tripped = False
        self.over_pressure_tripped = False
        self.watchdog_trips = 0
        self.over_pressure_trips = 0
        self.vent_commands = 0
        self.setpoint_commands = 0
        # Misbehaviour for tests: these chambers' valves are stuck open to the supply.
        self.stuck_open = np.zeros(CHAMBER_COUNT, dtype=bool)

    # ---- inputs --------------------------------------------------------------------------

    def feed_watchdog(self, now: float) -> None:
        with self._lock:
            self.advance(now)
            self._last_fed = now

    def apply_setpoints(self, setpoints_pa: np.ndarray, now: float) -> None:
        """New set-points (already range-checked by the front-end); clears latched trips."""
        with self._lock:
            self.advance(now)
            self.setpoints = np.clip(
                np.asarray(setpoints_pa, dtype=float), 0.0, self.config.max_setpoint_pa
            )
            self.vented = False
            self.watchdog_tripped = False
            self.over_pressure_tripped = False
            self.setpoint_commands += 1

    def vent(self, now: float) -> None:
        with self._lock:
            self.advance(now)
            self.setpoints = np.zeros(CHAMBER_COUNT)
            self.vented = True
            self.vent_commands += 1

    # ---- time ----------------------------------------------------------------------------

    def _targets(self) -> np.ndarray:
        return np.where(self.stuck_open, np.inf, self.setpoints)

    def _step(self, dt: float) -> None:
        self._bank.step(self._targets(), self.vented, dt)
        if not self.vented and np.any(self._bank.pressures > self.config.over_pressure_pa):
            self._trip(over_pressure=True)

    def _trip(self, over_pressure: bool) -> None:
        self.vented = True
        self.setpoints = np.zeros(CHAMBER_COUNT)
        if over_pressure:
            self.over_pressure_tripped = True
            self.over_pressure_trips += 1
        else:
            self.watchdog_tripped = True
            self.watchdog_trips += 1

    def advance(self, now: float) -> None:
        """Run the chambers up to ``now``; trip the watchdog at its exact deadline."""
        with self._lock:
            if now <= self._time:
                return
            deadline = self._last_fed + self.config.watchdog_s
            if not self.watchdog_tripped and self._time < deadline <= now:
                self._step(deadline - self._time)
                self._time = deadline
                self._trip(over_pressure=False)
            self._step(now - self._time)
            self._time = now

    # ---- outputs -------------------------------------------------------------------------

    def pressures(self, now: float) -> np.ndarray:
        with self._lock:
            self.advance(now)
            return self._bank.pressures.copy()

    def flags(self) -> int:
        with self._lock:
            flags = 0
            if self.watchdog_tripped:
                flags |= FLAG_WATCHDOG_VENTED
            if self.over_pressure_tripped:
                flags |= FLAG_OVER_PRESSURE
            if not self.vented and np.any(self._bank.supply_low(self.setpoints)):
                flags |= FLAG_SUPPLY_LOW
            return flags

    def board_ms(self, now: float) -> int:
        return int((now - self._start) * 1000.0) % BOARD_MS_MODULO
