"""python-can glue shared by the CAN backend and the CAN board emulator."""

from __future__ import annotations

from typing import Any

import can

from fma_gripper_driver.protocol.can import CanFrame


def open_bus(interface: str, channel: str, bitrate: int) -> Any:
    """A python-can bus. ``udp_multicast`` is kept on this host (hop limit 0)."""
    kwargs: dict[str, Any] = {'interface': interface, 'channel': channel}
    if interface == 'udp_multicast':
        kwargs['hop_limit'] = 0
    elif interface != 'virtual':
        kwargs['bitrate'] = bitrate
    return can.Bus(**kwargs)


def to_message(frame: CanFrame) -> can.Message:
    return can.Message(
        arbitration_id=frame.arbitration_id, data=frame.data, is_extended_id=False
    )


def from_message(message: can.Message) -> CanFrame | None:
    """Our frames are classic data frames with 11-bit ids; anything else is not ours."""
    if message.is_extended_id or message.is_remote_frame or message.is_error_frame:
        return None
    if getattr(message, 'is_fd', False):
        return None
    return CanFrame(message.arbitration_id, bytes(message.data))
