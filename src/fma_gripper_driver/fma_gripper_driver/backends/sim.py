"""``sim`` backend: an in-process board (the same model ``fake_valve_board`` runs)."""

from __future__ import annotations

from collections.abc import Callable
import time

import numpy as np

from fma_gripper_driver.backends.base import Backend, BoardInfo, BoardState
from fma_gripper_driver.emulator.board_model import BoardConfig, BoardCore
from grasp_common.chambers import CHAMBER_COUNT


class SimBackend(Backend):
    """Chambers follow their set-points through the pneumatic lag; the watchdog is real.

    Like the serial link, a set-point is "transmitted" only when it changes; every call
    feeds the board's watchdog, as the serial heartbeat would. If the driver stops calling
    for 500 ms, the simulated board vents and says so in its flags.
    """

    kind = 'sim'

    def __init__(
        self,
        config: BoardConfig | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__()
        self.config = config or BoardConfig()
        self.clock = clock
        self.board = BoardCore(self.config, clock())
        self._last_sent: np.ndarray | None = None
        self._connected = False

    @property
    def hardware_id(self) -> str:
        return 'simulated board'

    def connect(self) -> BoardInfo:
        self._clear_lost()
        self._connected = True
        self._last_sent = None
        self.counters.connects += 1
        self.board.feed_watchdog(self.clock())
        return BoardInfo('sim', CHAMBER_COUNT, float(self.config.max_setpoint_pa))

    def close(self) -> None:
        self._connected = False

    def send_setpoints(self, pressures_pa: np.ndarray) -> None:
        now = self.clock()
        setpoints = np.round(np.asarray(pressures_pa, dtype=float))
        if self._last_sent is None or not np.array_equal(setpoints, self._last_sent):
            self.board.apply_setpoints(setpoints, now)
            self._last_sent = setpoints
            self.counters.tx_messages += 1
        self.board.feed_watchdog(now)

    def vent(self, timeout: float) -> bool:
        self.board.vent(self.clock())
        self._last_sent = np.zeros(CHAMBER_COUNT)
        self.counters.tx_messages += 1
        return True

    def read_state(self) -> BoardState | None:
        now = self.clock()
        pressures = self.board.pressures(now)
        self.counters.rx_messages += 1
        return BoardState(pressures, self.board.flags(), now, self.board.board_ms(now))
