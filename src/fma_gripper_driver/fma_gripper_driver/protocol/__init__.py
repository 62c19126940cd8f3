"""The valve board's wire protocols, version 1 (docs/architecture.md), as pure codecs.

``flags`` holds the board status bits both protocols carry, ``serial`` the ASCII line codec
and ``can`` the CAN frame codec. No I/O and no ROS here: the driver's backends and the board
emulator share these modules, so the two ends can never disagree on the wire format.
"""
