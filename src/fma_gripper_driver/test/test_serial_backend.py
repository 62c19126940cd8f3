"""The serial backend against the board emulator on a pty (real threads, real time)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from fma_gripper_driver.backends.base import BackendError
from fma_gripper_driver.backends.serial_link import SerialBackend
from fma_gripper_driver.emulator.fake_board import Misbehaviour
from fma_gripper_driver.protocol.serial import InfoRequest, Ping, SetPoints, Vent

SETPOINTS = np.array([100_000, 0, 0, 0, 50_000, 0, 0, 0, 20_000], dtype=float)


@pytest.fixture
def backends():
    opened: list[SerialBackend] = []

    def open_backend(port: str, **kwargs) -> SerialBackend:
        backend = SerialBackend(port, **kwargs)
        opened.append(backend)
        return backend

    yield open_backend
    for backend in opened:
        backend.close()


def test_connect_asks_info_and_setpoints_reach_the_board(pty_board, backends, serve):
    board = pty_board()
    backend = backends(board.port)
    info = backend.connect()
    assert (info.firmware, info.chambers, info.max_pa) == ('fma-emu-1.0', 9, 250_000.0)
    assert isinstance(board.emulator.received[0], InfoRequest)
    serve(backend, SETPOINTS, lambda: np.array_equal(board.emulator.core.setpoints, SETPOINTS))
    assert SetPoints(1, tuple(int(p) for p in SETPOINTS)) in board.emulator.received
    state = serve(
        backend,
        SETPOINTS,
        lambda: (s := backend.read_state()) is not None and s.pressures_pa[0] > 90_000 and s,
    )
    assert state.pressures_pa[4] == pytest.approx(50_000, rel=0.1)
    assert state.flags == 0
    assert backend.lost_reason() is None


def test_heartbeat_keeps_the_board_watchdog_fed_and_closing_lets_it_trip(
    pty_board, backends, serve, wait_until
):
    board = pty_board()
    backend = backends(board.port, heartbeat_period=0.1)
    backend.connect()
    serve(
        backend,
        SETPOINTS,
        lambda: sum(isinstance(m, Ping) for m in board.emulator.received) >= 8,
    )
    assert not board.emulator.core.watchdog_tripped
    assert board.emulator.core.setpoints.any()
    backend.close()  # the host goes away without a word: the board must vent on its own
    wait_until(lambda: board.emulator.core.watchdog_tripped, timeout=1.5)
    assert board.emulator.core.vented


def test_a_hung_control_loop_stops_the_heartbeat_and_the_board_vents(
    pty_board, backends, serve, wait_until
):
    board = pty_board()
    backend = backends(board.port, heartbeat_period=0.1)
    backend.connect()
    core = board.emulator.core
    serve(backend, SETPOINTS, lambda: np.array_equal(core.setpoints, SETPOINTS))
    hung = time.monotonic()  # the link threads run on, but nobody calls send_setpoints
    wait_until(lambda: core.watchdog_tripped, timeout=2.0)
    assert 0.5 < time.monotonic() - hung < 1.5
    assert backend.lost_reason() is None  # the link itself is fine


def test_vent_waits_for_the_ack(pty_board, backends):
    board = pty_board()
    backend = backends(board.port)
    backend.connect()
    assert backend.vent(0.5)
    assert isinstance(board.emulator.received[-1], Vent)
    assert board.emulator.core.vent_commands == 1


def test_dropped_acks_are_resent_and_counted(pty_board, backends, serve):
    # seed 2: no run of four drops in the first hundreds of replies, so nothing is lost
    board = pty_board(Misbehaviour(drop_replies=0.3), seed=2)
    backend = backends(board.port)
    backend.connect()
    core = board.emulator.core
    for step in range(1, 16):
        wanted = np.round(SETPOINTS * step / 15)
        serve(backend, wanted, lambda w=wanted: np.array_equal(core.setpoints, w))
    assert backend.lost_reason() is None
    assert backend.counters.retries > 0
    assert backend.counters.ack_timeouts == backend.counters.retries
    assert board.emulator.counters.replies_dropped > 0


def test_a_board_that_stops_answering_loses_the_link_after_three_resends(
    pty_board, backends, serve
):
    board = pty_board()
    backend = backends(board.port, ack_timeout=0.1, max_retries=3)
    backend.connect()
    board.emulator.misbehaviour.drop_replies = 1.0
    reason = serve(backend, np.zeros(9), backend.lost_reason, timeout=2.0)
    assert 'no reply to SET seq 1' in reason and 'after 4 attempts of 100 ms' in reason
    assert backend.counters.retries == 3


def test_a_silent_board_loses_the_link(pty_board, backends, serve):
    board = pty_board()
    backend = backends(board.port)
    backend.connect()
    board.emulator.misbehaviour.silent = True
    assert 'no reply' in serve(backend, np.zeros(9), backend.lost_reason, timeout=2.0)


def test_garbage_and_bad_checksums_are_survived_and_counted(pty_board, backends, serve):
    board = pty_board(Misbehaviour(garbage=0.5, corrupt_checksums=0.1), seed=6)
    backend = backends(board.port)
    backend.connect()
    core = board.emulator.core
    for step in range(1, 16):
        wanted = np.round(SETPOINTS * step / 15)
        serve(backend, wanted, lambda w=wanted: np.array_equal(core.setpoints, w))
    serve(backend, SETPOINTS, lambda: backend.counters.checksum_errors > 0)
    counters = backend.counters
    assert backend.lost_reason() is None
    assert counters.garbage_bytes > 0
    assert board.emulator.counters.garbage_sent > 0
    assert backend.read_state() is not None


def test_unplugging_is_detected_as_a_read_or_write_error(pty_board, backends, wait_until):
    board = pty_board()
    backend = backends(board.port)
    backend.connect()
    board.disconnect(duration=None)
    reason = wait_until(backend.lost_reason, timeout=2.0)
    assert 'device reports readiness to read but returned no data' in reason or 'Errno 5' in reason
    with pytest.raises(BackendError):
        backend.send_setpoints(SETPOINTS)
    assert not backend.vent(0.2)


def test_a_setpoint_the_board_refuses_loses_the_link_instead_of_keeping_old_values(
    pty_board, backends, serve
):
    board = pty_board(max_setpoint_pa=100_000)
    backend = backends(board.port)
    backend.connect()
    reason = serve(backend, np.full(9, 150_000.0), backend.lost_reason, timeout=2.0)
    assert 'NAK RANGE' in reason
    assert backend.counters.naks['RANGE'] == 1


def test_clear_errors_for_wrong_ports(tmp_path, backends, pty_board):
    with pytest.raises(BackendError, match=r"cannot open serial port '/nonexistent/tty'"):
        backends('/nonexistent/tty').connect()
    # loop:// echoes our own INFO back: that is not a valve board
    with pytest.raises(BackendError, match="no valve board answers on 'loop://'"):
        backends('loop://', ack_timeout=0.02, max_retries=1).connect()
    board = pty_board()
    backends(board.port).connect()
    with pytest.raises(BackendError, match='exclusively lock'):
        backends(board.port).connect()


class _ExplodingPort:
    """A port object whose reads hit a bug (not a serial error)."""

    def reset_input_buffer(self) -> None:
        pass

    @property
    def in_waiting(self) -> int:
        raise RuntimeError('bug in a driver')

    def write(self, data: bytes) -> int:
        return len(data)

    def close(self) -> None:
        pass


def test_an_unexpected_error_in_a_link_thread_is_a_lost_link_not_silence(backends):
    backend = backends('fake://', serial_factory=lambda *args, **kwargs: _ExplodingPort())
    with pytest.raises(BackendError, match='internal error in the reader thread'):
        backend.connect()
