"""The CAN backend against the board emulator on python-can's virtual bus (one process)."""

from __future__ import annotations

import numpy as np
import pytest

from fma_gripper_driver.backends.base import BackendError
from fma_gripper_driver.backends.can_link import CanBackend
from fma_gripper_driver.protocol.can import HostHeartbeat, SetPointFrame, VentFrame

SETPOINTS = np.array([100_000, 0, 0, 0, 50_000, 0, 0, 0, 20_000], dtype=float)


@pytest.fixture
def backend(can_channel):
    link = CanBackend('virtual', can_channel, heartbeat_period=0.1, link_timeout=0.5)
    yield link
    link.close()


def test_setpoints_reach_the_board_and_state_comes_back(can_board, backend, serve):
    board = can_board()
    info = backend.connect()
    assert info.chambers == 9
    core = board.emulator.core
    serve(backend, SETPOINTS, lambda: np.array_equal(core.setpoints, SETPOINTS))
    received = list(board.emulator.received)
    assert any(isinstance(f, HostHeartbeat) for f in received)
    assert {f.finger for f in received if isinstance(f, SetPointFrame)} == {1, 2, 3}
    state = serve(
        backend,
        SETPOINTS,
        lambda: (s := backend.read_state()) is not None and s.pressures_pa[0] > 90_000 and s,
    )
    assert not core.watchdog_tripped
    assert state.pressures_pa[4] == pytest.approx(50_000, rel=0.1)
    assert backend.lost_reason() is None


def test_vent_frame_vents_the_board(can_board, backend, serve, wait_until):
    board = can_board()
    backend.connect()
    serve(backend, SETPOINTS, lambda: board.emulator.core.setpoints.any())
    assert backend.vent(0.1)
    wait_until(lambda: any(isinstance(f, VentFrame) for f in board.emulator.received), timeout=1)
    wait_until(lambda: board.emulator.core.vented, timeout=1.0)


def test_no_board_on_the_bus_is_a_clear_error(backend):
    with pytest.raises(BackendError, match='no valve board on CAN virtual:fma-test-'):
        backend.connect()


def test_the_board_vents_when_the_host_heartbeat_stops(can_board, backend, serve, wait_until):
    board = can_board()
    backend.connect()
    serve(backend, SETPOINTS, lambda: board.emulator.core.setpoints.any())
    backend.close()
    wait_until(lambda: board.emulator.core.watchdog_tripped, timeout=1.5)


def test_a_hung_control_loop_stops_the_heartbeat(can_board, backend, serve, wait_until):
    board = can_board()
    backend.connect()
    core = board.emulator.core
    serve(backend, SETPOINTS, lambda: np.array_equal(core.setpoints, SETPOINTS))
    wait_until(lambda: core.watchdog_tripped, timeout=2.0)  # bus and threads are fine
    assert backend.lost_reason() is None


def test_a_board_that_leaves_the_bus_loses_the_link(can_board, backend, wait_until):
    board = can_board()
    backend.connect()
    board.disconnect(duration=None)
    reason = wait_until(backend.lost_reason, timeout=2.0)
    assert 'no frame from the board' in reason
