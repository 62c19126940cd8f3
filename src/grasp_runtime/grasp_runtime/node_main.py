"""The ``main()`` of a node process: init, spin until stopped, always destroy and shut down.

One implementation for every node of the workspace, because the way a ROS 2 Python process
stops has a trap: a signal that shuts the context down while the executor is between waits
makes rclpy raise ``RCLError`` (a ``RuntimeError``) instead of ``ExternalShutdownException``.
That is a clean stop too (exit 0), not a traceback and exit 1; it was seen in CI for the
driver on SIGTERM, and every node needed the same fix. :func:`stopped_by_signal` is that rule
for the tools that spin their own loop with rclpy's signal handlers (bag_record, bag_play).
"""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def stopped_by_signal(error: BaseException) -> bool:
    """Whether ``error``, raised out of a spin or a publish, is how a stop signal ends it.

    rclpy's handler shuts the context down before the ``KeyboardInterrupt``; a
    ``RuntimeError`` once the context is down (``RCLError``, or pybind11's wrapping of the
    ``KeyboardInterrupt`` raised inside a message conversion) is the same stop.
    """
    if isinstance(error, (KeyboardInterrupt, ExternalShutdownException)):
        return True
    return isinstance(error, RuntimeError) and not rclpy.ok()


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
    except (KeyboardInterrupt, ExternalShutdownException, RuntimeError) as error:
        if not stopped_by_signal(error):
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
