"""How the workspace's processes run and stop: :func:`run_node`, the ``main()`` of every
node (:func:`run_nodes` for several in one process), built of :func:`ros_process` (rclpy
without its signal handlers, stop signals recorded) and :func:`spin_until_stopped`, which
the tools that spin their own loop use too, on :func:`fastest_executor`;
:class:`StopRequest`, a stop signal remembered;
and :mod:`grasp_runtime.processes` for installed executables run as children.

The rclpy parts are loaded on first use, so that a process without ROS (the valve board
emulator) can take :class:`StopRequest` without loading rclpy.
"""

from typing import Any

from grasp_runtime.stop_request import StopRequest, StopRequestedError

__all__ = ['STOP_POLL_S', 'StopRequest', 'StopRequestedError', 'fastest_executor',
           'ros_process', 'run_node', 'run_nodes', 'spin_until_stopped']
_FROM_NODE_MAIN = ('STOP_POLL_S', 'fastest_executor', 'ros_process', 'run_node', 'run_nodes',
                   'spin_until_stopped')


def __getattr__(name: str) -> Any:
    if name in _FROM_NODE_MAIN:
        from grasp_runtime import node_main

        return getattr(node_main, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
