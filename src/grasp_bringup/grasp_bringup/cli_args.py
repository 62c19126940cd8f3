"""Split a command line into the tool's own arguments and the ROS ones (no ROS here).

``rclpy.utilities.remove_ros_args`` would also drop the tool's ``old:=new`` arguments (it
takes them for the deprecated bare remapping syntax), and rcl would apply them as global
remappings; so only what follows ``--ros-args`` (up to a ``--``) goes to rclpy.
"""

from __future__ import annotations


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
