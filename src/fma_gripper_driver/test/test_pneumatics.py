"""The first-order chamber model (pure)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fma_gripper_driver.pneumatics import ChamberBank, PneumaticConfig


def test_step_response_reaches_63_percent_after_one_time_constant():
    bank = ChamberBank(PneumaticConfig(time_constant_s=0.2))
    setpoints = np.full(9, 100_000.0)
    for _ in range(20):  # 20 steps of 10 ms = one time constant
        bank.step(setpoints, False, 0.01)
    assert bank.pressures[0] == pytest.approx(100_000.0 * (1 - math.exp(-1)), rel=1e-9)


def test_large_steps_are_exact_and_stable():
    bank = ChamberBank(PneumaticConfig(time_constant_s=0.1))
    bank.step(np.full(9, 50_000.0), False, 0.3)
    assert bank.pressures[4] == pytest.approx(50_000.0 * (1 - math.exp(-3)))
    bank.step(np.full(9, 50_000.0), False, 1000.0)
    assert bank.pressures[4] == pytest.approx(50_000.0)


def test_supply_pressure_bounds_every_chamber():
    config = PneumaticConfig(time_constant_s=0.05, supply_pressure_pa=200_000.0)
    bank = ChamberBank(config)
    for _ in range(100):
        bank.step(np.full(9, 400_000.0), False, 0.05)
    assert bank.pressures.max() == pytest.approx(200_000.0)
    assert bank.supply_low(np.full(9, 400_000.0)).all()
    assert not bank.supply_low(np.full(9, 150_000.0)).any()


def test_venting_drops_at_the_vent_rate_down_to_atmosphere():
    config = PneumaticConfig(vent_rate_pa_per_s=100_000.0)
    bank = ChamberBank(config)
    bank.pressures[:] = 50_000.0
    bank.step(np.full(9, 50_000.0), True, 0.1)
    assert bank.pressures[0] == pytest.approx(40_000.0)
    bank.step(np.full(9, 50_000.0), True, 10.0)
    assert bank.pressures.tolist() == [0.0] * 9


def test_per_chamber_vent_mask():
    bank = ChamberBank(PneumaticConfig())
    bank.pressures[:] = 10_000.0
    vented = np.zeros(9, dtype=bool)
    vented[0] = True
    bank.step(np.full(9, 10_000.0), vented, 0.001)
    assert bank.pressures[0] < 10_000.0
    assert bank.pressures[1] == pytest.approx(10_000.0)


@pytest.mark.parametrize('field', ['time_constant_s', 'supply_pressure_pa', 'vent_rate_pa_per_s'])
def test_nonpositive_parameters_are_refused(field):
    with pytest.raises(ValueError, match=field):
        ChamberBank(PneumaticConfig(**{field: 0.0}))
