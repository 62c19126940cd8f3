"""The loop first: a process of the control loop asks the kernel for a real-time priority.

On a robot's computer other work shares the cores. Under Linux's default scheduler a busy
process and the loop's processes take turns, and a frame that arrives while its process waits
for a core waits with it. A thread under ``SCHED_FIFO`` runs as soon as it is ready, ahead of
every normal thread. The loop's processes (camera, vision and control, driver) ask for it with
their ``realtime_priority`` parameter (1-99; 0: stay a normal process), every thread of the
process at once (the DDS threads that deliver messages too); the recorder and the tools do not
ask. Where the platform refuses (no ``CAP_SYS_NICE``, an ``rtprio`` limit of 0 in
``/etc/security/limits.conf``, a container, not Linux), the process says so once in its log
and runs as it would have: the loop's targets are measured without it too
(``bench/live_loop.py --no-realtime``). The kernel's real-time throttling
(``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by default) keeps a runaway loop from taking
a core away from everything else. No ROS here.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path


@dataclass(frozen=True)
class PriorityResult:
    """What was asked and what came of it, for one line of the log."""

    asked: int  # the SCHED_FIFO priority asked for; 0: none asked
    granted: bool
    threads: int  # the threads of the process that got it
    message: str


def process_threads(pid: int | None = None) -> list[int]:
    """The thread ids of process ``pid`` (this one by default); [pid] where /proc has none."""
    pid = os.getpid() if pid is None else pid
    try:
        return sorted(int(name) for name in os.listdir(f'/proc/{pid}/task'))
    except OSError:
        return [pid]


def request_realtime(priority: int, pid: int | None = None) -> PriorityResult:
    """Put every thread of the process under SCHED_FIFO at ``priority`` (1-99; 0 asks for
    nothing). Threads started afterwards inherit it from the thread that starts them."""
    if priority == 0:
        return PriorityResult(0, False, 0, 'realtime_priority 0: normal scheduling')
    if not 1 <= priority <= 99:
        raise ValueError(f'realtime_priority {priority}: 0 (none) or 1-99')
    if not hasattr(os, 'sched_setscheduler'):
        return PriorityResult(priority, False, 0, 'this platform has no SCHED_FIFO: '
                              'running at normal priority')
    threads = process_threads(pid)
    granted = 0
    error: OSError | None = None
    for tid in threads:
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            granted += 1
        except ProcessLookupError:  # the thread ended meanwhile
            continue
        except OSError as failure:
            error = failure
            break
    if error is not None or not granted:
        why = error.strerror if error is not None else 'no thread left'
        return PriorityResult(priority, False, granted, (
            f'cannot run under SCHED_FIFO priority {priority} ({why}): running at normal '
            f'priority; allow it with an rtprio limit for this user ({rtprio_hint()}) or '
            'set realtime_priority 0 to stop asking'))
    return PriorityResult(priority, True, granted,
                          f'SCHED_FIFO priority {priority} for {granted} threads')


def request_normal(pid: int | None = None) -> None:
    """Every thread of the process back under the normal scheduler (SCHED_OTHER)."""
    for tid in process_threads(pid):
        try:
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        except OSError:  # ended, or never was real-time
            continue


def rtprio_hint() -> str:
    """Where real-time priority is granted on a Linux system, for the refusal message."""
    if Path('/etc/security/limits.conf').exists():
        return '"@realtime - rtprio 99" in /etc/security/limits.conf, the user in group ' \
            'realtime'
    return 'ulimit -r, or CAP_SYS_NICE'


def realtime_priority_spec(default: int):
    """The ``realtime_priority`` parameter of a node of the loop (its process asks for it at
    start, :func:`grasp_runtime.node_main.run_nodes`)."""
    from grasp_runtime.parameter_spec import ParameterSpec

    return ParameterSpec(
        'realtime_priority', default, 'SCHED_FIFO priority (1-99) this process asks for at '
        'start, ahead of normal processes (one log line says when the platform refuses); '
        '0: normal scheduling. Several nodes in one process: the highest', 0, 99,
        read_only=True)
