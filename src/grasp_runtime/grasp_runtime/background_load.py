"""Busy-loop processes: the "robot's computer is never idle" of a benchmark or a demo.

Each child keeps one core busy with pure Python arithmetic (a normal, nice 0 process, as a
second application on the robot's computer would be) until its time is up: it ends by itself
even when whoever started it dies; :func:`stop_busy_loops` ends it earlier. It puts itself
under the normal scheduler at niceness 0 first, whatever its parent runs at (a benchmark's
listener at the driver's priority). No ROS here.
"""

from __future__ import annotations

from pathlib import Path
import sys

from grasp_runtime.processes import ChildProcess

#: The child's program: spin until the deadline given as its one argument (seconds).
BUSY_LOOP = '''
import sys, time
from grasp_runtime.priority import become_normal
become_normal()
deadline = time.monotonic() + float(sys.argv[1])
x = 0
while time.monotonic() < deadline:
    for _ in range(10_000):
        x = (x * 1103515245 + 12345) & 0xFFFFFFFF
'''


def start_busy_loops(count: int, seconds: float, log_dir: Path) -> list[ChildProcess]:
    """``count`` busy-loop processes (one core each), each ending after ``seconds``."""
    if count < 0:
        raise ValueError(f'background load {count}: a number of processes, 0 or more')
    if seconds <= 0:
        raise ValueError(f'background load for {seconds} s: must be positive')
    return [ChildProcess(f'busy_loop_{i}', [sys.executable, '-c', BUSY_LOOP, f'{seconds:g}'],
                         Path(log_dir) / f'busy_loop_{i}.log')
            for i in range(count)]


def stop_busy_loops(children: list[ChildProcess]) -> None:
    """End them now (SIGINT, then SIGTERM): a busy loop holds nothing to clean up."""
    for child in children:
        child.stop(sigint_timeout=1.0, sigterm_timeout=1.0)
