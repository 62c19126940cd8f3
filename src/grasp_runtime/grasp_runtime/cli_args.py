"""The command-line tools' shared pieces: argument types, and splitting off the ROS arguments.

No ROS here.

``rclpy.utilities.remove_ros_args`` would also drop the tool's ``old:=new`` arguments (it
takes them for the deprecated bare remapping syntax), and rcl would apply them as global
remappings; so only what follows ``--ros-args`` (up to a ``--``) goes to rclpy.
"""

from __future__ import annotations

import argparse
import math


def positive_number(text: str) -> float:
    """An argparse type: a finite number above 0 (seconds, rates)."""
    value = float(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f'{text}: must be a positive number')
    return value


def non_negative_number(text: str) -> float:
    """An argparse type: a finite number of at least 0."""
    value = float(text)
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f'{text}: must be zero or a positive number')
    return value


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """``[prog, *args]`` → (the tool's args, ``[prog, '--ros-args', ...]`` for rclpy.init)."""
    own: list[str] = []
    ros: list[str] = []
    in_ros = False
    for arg in argv[1:]:
        if arg == '--ros-args':
            in_ros = True
            ros.append(arg)
        elif in_ros and arg == '--':
            in_ros = False
            ros.append(arg)
        elif in_ros:
            ros.append(arg)
        else:
            own.append(arg)
    return own, [*argv[:1], *ros]
