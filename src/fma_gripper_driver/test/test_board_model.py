"""The board's own behaviour: watchdog, over-pressure, flags (pure, stepped time)."""

from __future__ import annotations

import numpy as np

from fma_gripper_driver.emulator.board_model import BoardConfig, BoardCore
from fma_gripper_driver.pneumatics import PneumaticConfig
from fma_gripper_driver.protocol.flags import (
    FLAG_OVER_PRESSURE,
    FLAG_SUPPLY_LOW,
    FLAG_WATCHDOG_VENTED,
)


def _board(**kwargs) -> BoardCore:
    return BoardCore(BoardConfig(**kwargs), now=0.0)


def test_board_powers_up_vented():
    board = _board()
    assert board.vented
    assert not board.pressures(0.1).any()


def test_watchdog_vents_500_ms_after_the_last_valid_line_and_latches():
    board = _board()
    board.apply_setpoints(np.full(9, 100_000.0), 0.0)
    board.feed_watchdog(0.0)
    for t in np.arange(0.05, 0.45, 0.05):
        board.feed_watchdog(float(t))  # fed every 50 ms: never trips
    assert not board.watchdog_tripped
    inflated = board.pressures(0.89)[0]  # last fed at 0.40: trips at 0.90
    assert not board.watchdog_tripped
    assert inflated > 90_000.0
    board.advance(0.9001)
    assert board.watchdog_tripped and board.vented
    assert board.flags() & FLAG_WATCHDOG_VENTED
    assert board.watchdog_trips == 1
    later = board.pressures(1.5)
    assert later.max() < inflated
    board.feed_watchdog(1.5)  # a heartbeat does not clear the trip ...
    assert board.flags() & FLAG_WATCHDOG_VENTED
    board.apply_setpoints(np.full(9, 1000.0), 1.6)  # ... new set-points do
    assert not board.flags() & FLAG_WATCHDOG_VENTED
    assert not board.vented


def test_watchdog_trips_at_its_exact_deadline_even_in_one_long_step():
    board = _board(pneumatics=PneumaticConfig(time_constant_s=0.1))
    board.apply_setpoints(np.full(9, 100_000.0), 0.0)
    board.advance(2.0)  # deadline 0.5: inflated until then, then vented for 1.5 s
    assert board.watchdog_tripped
    assert board.pressures(2.0).max() == 0.0


def test_vent_command_empties_without_a_flag():
    board = _board()
    board.apply_setpoints(np.full(9, 50_000.0), 0.0)
    board.feed_watchdog(0.3)
    board.vent(0.3)
    assert board.vented and board.flags() == 0
    assert not board.setpoints.any()


def test_setpoints_are_clamped_to_the_board_limit():
    board = _board(max_setpoint_pa=100_000)
    board.apply_setpoints(np.full(9, 500_000.0), 0.0)
    assert board.setpoints.max() == 100_000.0


def test_a_stuck_valve_trips_the_over_pressure_limit():
    board = _board(
        pneumatics=PneumaticConfig(time_constant_s=0.05, supply_pressure_pa=300_000.0),
        over_pressure_pa=275_000.0,
    )
    board.stuck_open[4] = True
    board.apply_setpoints(np.zeros(9), 0.0)
    for t in np.arange(0.01, 0.4, 0.01):
        board.feed_watchdog(float(t))
    assert board.over_pressure_tripped and board.vented
    assert board.flags() & FLAG_OVER_PRESSURE
    assert board.over_pressure_trips == 1


def test_supply_low_flag_when_a_setpoint_is_above_the_supply():
    board = _board(pneumatics=PneumaticConfig(supply_pressure_pa=100_000.0))
    board.apply_setpoints(np.full(9, 150_000.0), 0.0)
    assert board.flags() & FLAG_SUPPLY_LOW
    board.vent(0.1)
    assert not board.flags() & FLAG_SUPPLY_LOW


def test_board_ms_counts_milliseconds_since_power_up():
    board = BoardCore(BoardConfig(), now=100.0)
    assert board.board_ms(101.2345) == 1234
