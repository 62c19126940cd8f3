"""Valve-board backends behind one interface (:class:`~.base.Backend`)."""

from fma_gripper_driver.backends.base import (
    Backend,
    BackendError,
    BoardInfo,
    BoardState,
    LinkCounters,
    LinkLostError,
)
from fma_gripper_driver.backends.factory import BACKEND_KINDS, BackendSettings, create_backend

__all__ = [
    'BACKEND_KINDS',
    'Backend',
    'BackendError',
    'BackendSettings',
    'BoardInfo',
    'BoardState',
    'LinkCounters',
    'LinkLostError',
    'create_backend',
]
