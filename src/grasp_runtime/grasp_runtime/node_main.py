"""How every ROS process of the workspace runs and stops: :func:`run_node` and its parts.

rclpy's own signal handlers (what a plain ``rclpy.init()`` installs) shut the context down
inside the signal and then raise ``KeyboardInterrupt`` wherever Python happens to be. That
broke shutdown three ways. ``ros2 launch`` without a terminal forwards SIGINT, so Ctrl-C
reaches every node twice, and the second one landed in ``destroy_node`` (every node died
there with exit -2, the driver half-way through its vent) or in ``bag_record``'s last
compression (no ``metadata.yaml``). A single one could land inside a message conversion in
``take_message``, which pybind11 reports as ``RuntimeError: Unable to convert call argument
'0' to Python object`` (the supervisor exited 1, one launch shutdown in three). And whatever
a node logged while it was destroyed came after the context was gone: "Failed to publish log
message to rosout: publisher's context is invalid".

So rclpy is initialised without its handlers and a :class:`StopRequest` records SIGINT and
SIGTERM instead (:func:`ros_process`); the spin loop looks at it between two callbacks
(:func:`spin_until_stopped`); then the node is destroyed while its context is still valid
(its ``destroy_node`` may still publish and log, e.g. the driver's vent), and only then is
the context shut down. Signals after the first are counted and ignored, until the process
has exited.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
import contextlib

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from grasp_runtime.stop_request import StopRequest

# Longest a stop signal waits to be seen: the spin loop's wait between two looks.
STOP_POLL_S = 0.1


@contextlib.contextmanager
def ros_process(args: list[str] | None = None) -> Iterator[StopRequest]:
    """``rclpy.init(args)`` without rclpy's signal handlers, for the block; then shut down.

    Yields the :class:`StopRequest` that records SIGINT and SIGTERM from before ``init``
    until the process exits (once one arrived, later ones are ignored to the end). The
    block destroys its nodes; ``rclpy.try_shutdown()`` runs after that, however it ends.
    """
    with StopRequest(keep_after_stop=True) as stop:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            yield stop
        finally:
            rclpy.try_shutdown()


def spin_until_stopped(executor: Executor, stop: StopRequest,
                       until: Callable[[], bool] = lambda: False) -> None:
    """Execute callbacks until a stop signal, ``until()``, or the shutdown of the context.

    The signal is seen between two callbacks (within :data:`STOP_POLL_S` when idle), never
    inside one. A shutdown by ``rclpy.shutdown()`` elsewhere in the process is a stop too.
    """
    context = executor.context
    try:
        while not stop.requested and context.ok() and not until():
            executor.spin_once(timeout_sec=STOP_POLL_S)
    except ExternalShutdownException:
        pass


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> None:
    """The ``main()`` of a node: spin ``make_node()`` until SIGINT, SIGTERM or shutdown.

    Then the node is destroyed (its context still valid) and the context shut down, however
    the spin ended; signals during that are ignored. A real error, including one raised by
    ``make_node``, propagates after that clean-up.
    """
    with ros_process(args) as stop:
        node = make_node()
        executor = SingleThreadedExecutor()
        try:
            executor.add_node(node)
            spin_until_stopped(executor, stop)
        finally:
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
