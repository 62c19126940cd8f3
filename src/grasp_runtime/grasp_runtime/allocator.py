"""Frames without page faults: glibc's allocator told to keep the memory of freed frames.

A 640×480 rgb8 frame is 900 KB, above glibc's threshold for serving an allocation by
``mmap`` (128 KB, raised at run time only to the largest block freed so far, and then undone
by trimming). So each frame a process receives was copied into fresh pages three times (Fast
DDS's sample, the deserialised message, the Python ``array``), every page faulted in and
zeroed by the kernel, and handed back on ``free``: 3.2-3.7 ms of CPU a frame in a subscriber
that did nothing else, against 0.81-0.87 ms with the two settings below (frames at 60 Hz,
``getrusage``: ``python bench/loop_costs.py --parts receive``). The camera, the tracker and the
recorder all handle such frames, at 30-60 Hz.

:func:`keep_freed_memory` (called by :func:`grasp_runtime.node_main.ros_process` for every
process of the workspace) sets ``M_MMAP_THRESHOLD`` to 16 MB (frames up to 1920×1080×3 come
from the heap and go back to it) and ``M_TRIM_THRESHOLD`` to 64 MB (the heap keeps up to that
much freed memory instead of returning it to the kernel after every frame): the same as
``MALLOC_MMAP_THRESHOLD_=16777216 MALLOC_TRIM_THRESHOLD_=67108864`` in the environment,
which it leaves alone when either is set. Not glibc (musl, macOS): nothing is done. No ROS here.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
from typing import Any

#: From glibc's <malloc.h>.
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3

MMAP_THRESHOLD_BYTES = 16 * 1024 * 1024
TRIM_THRESHOLD_BYTES = 64 * 1024 * 1024
ENVIRONMENT = ('MALLOC_MMAP_THRESHOLD_', 'MALLOC_TRIM_THRESHOLD_')


def _glibc() -> Any | None:
    """The C library when it is glibc (it has ``mallopt`` and ``gnu_get_libc_version``)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6')
    except OSError:
        return None
    if not (hasattr(libc, 'mallopt') and hasattr(libc, 'gnu_get_libc_version')):
        return None
    return libc


def keep_freed_memory(libc: Any | None = None) -> bool:
    """Tell glibc to serve frame-sized blocks from the heap and keep them when freed; whether
    it did (False: not glibc, a setting refused, or the user's own ``MALLOC_*_`` variables)."""
    if any(name in os.environ for name in ENVIRONMENT):
        return False
    libc = _glibc() if libc is None else libc
    if libc is None:
        return False
    return bool(libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and \
        bool(libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
