"""Build the backend a ``backend`` parameter names, with its settings."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import time

from fma_gripper_driver.backends.base import Backend
from fma_gripper_driver.emulator.board_model import BoardConfig

BACKEND_KINDS = ('sim', 'serial', 'can')


@dataclass
class BackendSettings:
    kind: str = 'sim'
    port: str = '/dev/ttyUSB0'
    baudrate: int = 115200
    can_interface: str = 'socketcan'
    can_channel: str = 'can0'
    can_bitrate: int = 500_000
    ack_timeout: float = 0.1
    max_retries: int = 3
    heartbeat_period: float = 0.1
    link_timeout: float = 0.5
    sim_board: BoardConfig = field(default_factory=BoardConfig)


def create_backend(
    settings: BackendSettings, clock: Callable[[], float] = time.monotonic
) -> Backend:
    """The backend for ``settings.kind``; raises ValueError for an unknown kind."""
    if settings.kind == 'sim':
        from fma_gripper_driver.backends.sim import SimBackend

        return SimBackend(settings.sim_board, clock=clock)
    if settings.kind == 'serial':
        from fma_gripper_driver.backends.serial_link import SerialBackend

        return SerialBackend(
            settings.port,
            baudrate=settings.baudrate,
            ack_timeout=settings.ack_timeout,
            max_retries=settings.max_retries,
            heartbeat_period=settings.heartbeat_period,
            clock=clock,
        )
    if settings.kind == 'can':
        from fma_gripper_driver.backends.can_link import CanBackend

        return CanBackend(
            settings.can_interface,
            settings.can_channel,
            bitrate=settings.can_bitrate,
            heartbeat_period=settings.heartbeat_period,
            link_timeout=settings.link_timeout,
            clock=clock,
        )
    raise ValueError(
        f'backend {settings.kind!r} is not one of {", ".join(BACKEND_KINDS)}'
    )
