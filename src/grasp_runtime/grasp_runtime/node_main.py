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

from collections.abc import Callable, Iterable, Iterator
import contextlib
import gc

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from grasp_runtime.allocator import keep_freed_memory
from grasp_runtime.opencv_threads import limit_opencv_threads
from grasp_runtime.priority import request_niceness, request_realtime
from grasp_runtime.stop_request import StopRequest

# What :func:`fastest_executor` names rclpy's EventsExecutor.
EVENTS_EXECUTOR = 'EventsExecutor'

# Longest a stop signal waits to be seen: the spin loop's wait between two looks.
STOP_POLL_S = 0.1


@contextlib.contextmanager
def ros_process(args: list[str] | None = None) -> Iterator[StopRequest]:
    """``rclpy.init(args)`` without rclpy's signal handlers, for the block; then shut down.

    First the allocator is told to keep freed frames (:mod:`grasp_runtime.allocator`) and
    OpenCV, where the process imported it, to run on the calling thread
    (:mod:`grasp_runtime.opencv_threads`).

    Yields the :class:`StopRequest` that records SIGINT and SIGTERM from before ``init``
    until the process exits (once one arrived, later ones are ignored to the end). The
    block destroys its nodes; ``rclpy.try_shutdown()`` runs after that, however it ends.
    """
    keep_freed_memory()  # frame-sized blocks from the heap: no page faults a frame
    limit_opencv_threads()  # no worker pool spinning on sched_yield beside the loop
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
    run_nodes(lambda: [make_node()], args)


def run_nodes(make_nodes: Callable[[], list[Node]], args: list[str] | None = None,
              make_executor: Callable[[], Executor] | None = None) -> None:
    """:func:`run_node` for several nodes in one process, on one executor (one thread).

    The nodes are destroyed in the order ``make_nodes`` gives them (the one that must stop
    first, first), each even if one before it fails to. When ``make_nodes`` raises, the
    nodes it made before are its own to destroy. ``make_executor``: the executor (made after
    the nodes; default :func:`fastest_executor`, said once in the first node's log when it
    has to be the SingleThreadedExecutor).
    """
    with ros_process(args) as stop:
        nodes = make_nodes()
        executor: Executor | None = None
        try:
            ask_for_priority(nodes)
            # What start-up made (modules, tables, compiled kernels) lives as long as the
            # process: out of the garbage collector's sight, a collection in the loop scans
            # only what the frames make.
            gc.collect()
            gc.freeze()
            if make_executor is not None:
                executor = make_executor()
            else:
                executor, name = fastest_executor(nodes=nodes)
                if name != EVENTS_EXECUTOR and nodes:
                    nodes[0].get_logger().info(f'spinning on the {name}')
            for node in nodes:
                executor.add_node(node)
            spin_until_stopped(executor, stop)
        finally:
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            with contextlib.ExitStack() as destroy:  # reversed: the first runs first
                for node in reversed(nodes):
                    destroy.callback(node.destroy_node)


def ask_for_priority(nodes: list[Node]) -> None:
    """The process asks for the lowest ``niceness`` and the highest ``realtime_priority``
    its nodes declare (none: it stays as it is), and says once in the first node's log what
    it got. Here, in the process's ``main``, not in a node: a test that makes a node in its
    own process must not change that process's priority."""
    def declared(name: str) -> list[int]:
        return [int(node.get_parameter(name).value) for node in nodes
                if node.has_parameter(name)]

    for values, request in ((declared('niceness'), lambda v: request_niceness(min(v))),
                            (declared('realtime_priority'), lambda v: request_realtime(max(v)))):
        if not values:
            continue
        logger = nodes[0].get_logger()
        result = request(values)
        if result.granted:
            logger.info(result.message)
        elif result.asked:
            logger.warning(result.message)


def fastest_executor(context: Context | None = None,
                     nodes: Iterable[Node] = ()) -> tuple[Executor, str]:
    """rclpy's EventsExecutor where this rclpy has it and ``nodes`` allow it, else the
    SingleThreadedExecutor; and which one it is, for the log.

    The SingleThreadedExecutor rebuilds its wait set in Python before every callback: with
    a tracker and a supervisor in one process (two nodes, their parameter services, timers
    and subscriptions) that took about a millisecond a callback, some 18 % of the process's
    time at 30 Hz (cProfile of ``vision_control``); in the camera, the driver and the
    recorder, which do little else, it was 25 %, 55 % and 83 % of their samples (py-spy,
    30 Hz). The EventsExecutor (rclpy ``experimental``, in Jazzy since rclpy 7.1)
    dispatches from C++ and took none of it. It cannot call a subscription callback that
    takes the message's ``MessageInfo`` too (rclpy 7.1.6: ``SystemError: null argument to
    internal routine`` in ``spin_once``): nodes with one get the SingleThreadedExecutor.
    """
    if any(_takes_message_info(node) for node in nodes):
        return SingleThreadedExecutor(context=context), 'SingleThreadedExecutor (a ' \
            'subscription callback takes MessageInfo, which the EventsExecutor cannot pass)'
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return SingleThreadedExecutor(context=context), 'SingleThreadedExecutor (this ' \
            'rclpy has no EventsExecutor)'
    return EventsExecutor(context=context), EVENTS_EXECUTOR


def _takes_message_info(node: Node) -> bool:
    with_info = Subscription.CallbackType.WithMessageInfo
    return any(getattr(subscription, '_callback_type', None) is with_info
               for subscription in node.subscriptions)
