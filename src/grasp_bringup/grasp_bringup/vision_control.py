"""``vision_control``: the snake tracker and the supervisor in one process, on one executor.

The loop's shortest path on one host. Run as five processes, a frame crosses camera →
snake_tracker → contact_monitor → supervisor → driver, and every hop is a DDS message and a
process that must be woken and scheduled (on a busy two-core machine that wait, not the
work, is most of the latency). Here the tracker measures the contacts itself
(``publish_contacts``) and hands each frame's outlines, contacts and status to the
supervisor by a call, before it makes and publishes its messages: the supervisor decides
within the tracker's callback, never behind the next image in the executor's queue. The
topics are all still published, for recorders, viewers and anyone else; ``/contacts`` has
this one publisher (start no ``contact_monitor`` beside it). The camera and the driver stay
processes of their own: the driver's vent on a command time-out must never wait behind
vision. Both nodes spin on one thread, on rclpy's EventsExecutor where rclpy has it
(:func:`grasp_runtime.node_main.fastest_executor`, as every process of the workspace).

    ros2 run grasp_bringup vision_control --ros-args \\
        --params-file snake_tracker.yaml --params-file supervisor.yaml

Parameters go to each node as usual: a params file's ``snake_tracker:`` and ``supervisor:``
sections, and on the command line ``-p snake_tracker:gamma:=1.5`` (a plain ``-p name:=value``
reaches both nodes). Stopping destroys the supervisor first (it vents when it was holding
pressure), then the tracker.
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node

from grasp_runtime import run_nodes
from grasp_supervisor.supervisor_node import SupervisorNode
from grasp_vision_snakes.pipeline import TrackedFrame
from grasp_vision_snakes.snake_tracker_node import SnakeTrackerNode


def make_nodes() -> list[Node]:
    """The supervisor (first: it stops first) and the tracker feeding it by calls."""
    supervisor = SupervisorNode(vision_topics=False)
    try:
        tracker = SnakeTrackerNode(publish_contacts=True)
    except BaseException:
        supervisor.destroy_node()
        raise

    def hand_over(frame: TrackedFrame) -> None:
        # The outlines as the polygon messages carry them (Point32: float32), so that the
        # supervisor decides on the values a subscriber of snakes/<object> would see.
        outlines = {name: outline.astype(np.float32) for name, outline in frame.outlines.items()}
        supervisor.take_vision(outlines, frame.contacts, frame.status)

    tracker.add_frame_listener(hand_over)
    return [supervisor, tracker]


def main(args: list[str] | None = None) -> None:
    run_nodes(make_nodes, args)


if __name__ == '__main__':
    main()
