"""The valve board's status flags, shared by both wire protocols.

The serial ``STA`` line (a hex field) and the CAN state frames (a uint8) carry the same bits,
the board model sets them and the driver core reacts to them; keeping them here, apart from
either codec, gives every side one definition of what a bit means.
"""

from __future__ import annotations

FLAG_WATCHDOG_VENTED = 0x01  # bit 0: the board vented because its watchdog was not fed
FLAG_OVER_PRESSURE = 0x02  # bit 1: a chamber exceeded the over-pressure limit; vented
FLAG_SUPPLY_LOW = 0x04  # bit 2: the supply cannot reach the set-points

#: What each known bit means, in bit order (the order :func:`flag_names` reports them in).
FLAG_DESCRIPTIONS: dict[int, str] = {
    FLAG_WATCHDOG_VENTED: 'vented by watchdog',
    FLAG_OVER_PRESSURE: 'over-pressure',
    FLAG_SUPPLY_LOW: 'supply low',
}

KNOWN_FLAGS = FLAG_WATCHDOG_VENTED | FLAG_OVER_PRESSURE | FLAG_SUPPLY_LOW


def flag_names(flags: int) -> list[str]:
    """Human-readable names of the bits set in a flags value (unknown bits named as such)."""
    names = [description for bit, description in FLAG_DESCRIPTIONS.items() if flags & bit]
    unknown = flags & ~KNOWN_FLAGS
    if unknown:
        names.append(f'unknown bits 0x{unknown:X}')
    return names


def describe_flags(flags: int | None) -> str:
    """One line for logs and diagnostics: ``unknown`` without a reading, ``none`` when clear."""
    if flags is None:
        return 'unknown'
    names = flag_names(flags)
    return ', '.join(names) if names else 'none'
