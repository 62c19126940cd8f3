"""Fixtures of fma_gripper_driver's tests: in-process boards on a pty or a virtual CAN bus."""

from __future__ import annotations

from collections.abc import Callable
import contextlib
import time
import uuid

import pytest

from fma_gripper_driver.emulator.board_model import BoardConfig, BoardCore
from fma_gripper_driver.emulator.fake_board import (
    CanBoardEmulator,
    Misbehaviour,
    SerialBoardEmulator,
)
from fma_gripper_driver.emulator.runners import CanBoardServer, PtyBoardServer


def _wait_until(predicate: Callable[[], object], timeout: float = 5.0, interval: float = 0.01):
    """Poll ``predicate`` until it is truthy; return its value or raise TimeoutError."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f'condition not met within {timeout} s')
        time.sleep(interval)


@pytest.fixture
def wait_until():
    return _wait_until


def _serve(backend, setpoints, until: Callable[[], object], timeout: float = 5.0):
    """Act as the driver's control loop: send ``setpoints`` every 20 ms until ``until()``."""
    from fma_gripper_driver.backends.base import BackendError

    deadline = time.monotonic() + timeout
    while True:
        with contextlib.suppress(BackendError):  # the link is down: keep checking
            backend.send_setpoints(setpoints)
        value = until()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f'condition not met within {timeout} s')
        time.sleep(0.02)


@pytest.fixture
def serve():
    return _serve


@pytest.fixture
def pty_board(tmp_path):
    """``pty_board(misbehaviour=None, seed=1, **board_config)`` → a running PtyBoardServer.

    The server keeps a symlink in tmp_path to its current pty (re-plugs change the pty).
    """
    servers: list[PtyBoardServer] = []

    def start(
        misbehaviour: Misbehaviour | None = None, seed: int = 1, **board_config
    ) -> PtyBoardServer:
        core = BoardCore(BoardConfig(**board_config), time.monotonic())
        emulator = SerialBoardEmulator(core, misbehaviour, seed=seed)
        server = PtyBoardServer(emulator, link_path=tmp_path / f'board{len(servers)}')
        server.start()
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.stop()


@pytest.fixture
def can_channel() -> str:
    """A virtual CAN bus name no other test uses."""
    return f'fma-test-{uuid.uuid4().hex[:8]}'


@pytest.fixture
def can_board(can_channel):
    """``can_board(misbehaviour=None, **board_config)`` → a CanBoardServer on ``can_channel``."""
    servers: list[CanBoardServer] = []

    def start(misbehaviour: Misbehaviour | None = None, **board_config) -> CanBoardServer:
        core = BoardCore(BoardConfig(**board_config), time.monotonic())
        server = CanBoardServer(CanBoardEmulator(core, misbehaviour), 'virtual', can_channel)
        server.start()
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.stop()
