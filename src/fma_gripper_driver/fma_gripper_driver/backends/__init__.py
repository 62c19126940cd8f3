"""Valve-board backends behind one interface (:class:`~.base.Backend`).

``sim`` (an in-process board), ``serial_link`` and ``can_link`` are the links; ``factory``
builds the one a ``backend`` parameter names; ``can_bus`` is the python-can glue the CAN link
shares with the CAN board emulator.
"""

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
