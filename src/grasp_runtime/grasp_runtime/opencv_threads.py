"""OpenCV on the calling thread only: no worker pool spinning beside the loop.

OpenCV runs a call such as ``cvtColor`` or ``GaussianBlur`` on a pool of one thread per core,
and its workers then wait for the next call by spinning on ``sched_yield`` for a while
before they sleep. The workspace's nodes call OpenCV on small images or regions, often, in
processes that share two cores with the rest of the graph: the pool's worker in the camera
took 7.6 % of a core at 60 Hz, three quarters of it in ``sched_yield`` (``perf``), and beside
a busy process at 60 Hz the camera and vision_control went from 44-50 and 42-48 % of a core
to 34-40 and 36-41 % on one thread; the tracker's own time per frame did not grow
(``bench/live_loop.py --rates 60 --background-load 1 --record``, three runs each, taking
turns; ``OPENCV_FOR_THREADS_NUM=2`` gives the pool back).

:func:`limit_opencv_threads` (called by :func:`grasp_runtime.node_main.ros_process` for every
process of the workspace) calls ``cv2.setNumThreads(1)`` in a process that has imported
OpenCV, unless the user set ``OPENCV_FOR_THREADS_NUM`` (OpenCV's own variable, which then
decides). A process without OpenCV is left alone: it is not imported for this. No ROS here.
"""

from __future__ import annotations

import os
import sys
from typing import Any

#: OpenCV's variable for its pool's size: when set, the user's choice stands.
ENVIRONMENT = 'OPENCV_FOR_THREADS_NUM'


def limit_opencv_threads(cv2: Any | None = None) -> bool:
    """Run OpenCV's calls on the calling thread (``cv2.setNumThreads(1)``) when this process
    has imported OpenCV; whether it did (False: no OpenCV here, or the user's own variable)."""
    if ENVIRONMENT in os.environ:
        return False
    cv2 = sys.modules.get('cv2') if cv2 is None else cv2
    if cv2 is None or not hasattr(cv2, 'setNumThreads'):
        return False
    cv2.setNumThreads(1)
    return True
