"""The ``main()`` of a node process: init, spin until stopped, always destroy and shut down.

One implementation for every node of the workspace, because the way a ROS 2 Python process
stops has a trap: a signal that shuts the context down while the executor is between waits
makes rclpy raise ``RCLError`` (a ``RuntimeError``) instead of ``ExternalShutdownException``.
That is a clean stop too (exit 0), not a traceback and exit 1; it was seen in CI for the
driver on SIGTERM, and every node needed the same fix.
"""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> None:
    """``rclpy.init(args)``, spin ``make_node()`` until Ctrl-C or shutdown, then clean up.

    The node is destroyed (its ``destroy_node`` may still publish, e.g. a last vent) and
    the context shut down however the spin ends. A real error, including one raised by
    ``make_node``, propagates after that clean-up.
    """
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
