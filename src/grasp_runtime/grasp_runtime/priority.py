"""The loop first: a process of the control loop asks the kernel for a higher priority.

On a robot's computer other work shares the cores. Under Linux's default scheduler a busy
process and the loop's processes take turns, and a frame that arrives while its process waits
for a core waits with it. Two ways ahead, both asked for once at start by the process's
``main`` (``grasp_runtime.node_main.run_nodes``), for every thread of the process (the DDS
threads that deliver messages too), from two parameters of the loop's nodes:

- ``niceness`` (-20..19; the default of the loop's nodes is below 0: camera -5, tracker and
  supervisor -10, driver -15): a normal process with a larger share of the CPU and the
  scheduler's preference on waking, ahead of a busy process at 0. Nothing is starved: a
  process below the loop still runs, only less. This is the default.
- ``realtime_priority`` (1-99; 0, the default: not asked): SCHED_FIFO, ahead of every normal
  thread, always. Opt-in: a real-time process that waits on the DDS traffic of a
  normal-priority one that other work starves stalls, and at 60 Hz the real-time graph
  showed half-second stalls (p99) where the default niceness met the 30 Hz targets. Give
  every process of the graph a real-time priority, or none.

Neither is inherited by the processes a process of the loop starts: both are set with
``SCHED_RESET_ON_FORK``, so that a child (a busy loop of a benchmark, a recorder, a tool run
from a node) starts under the normal scheduler at niceness 0. Without it, a benchmark whose
listener stood at the driver's SCHED_FIFO 30 started its "busy process" at SCHED_FIFO 30
too: a real-time busy loop above the whole graph, which starved the recorder and held the
camera at 31.5 of 60 frames a second.

Where the platform refuses (no ``CAP_SYS_NICE``, a ``nice``/``rtprio`` limit in
``/etc/security/limits.conf``, a container, not Linux), the process says so once in its log
and runs as it would have; the loop's targets are measured without either too
(``bench/live_loop.py --priority normal``). No ROS here.
"""

from __future__ import annotations

from collections.abc import Callable
import contextlib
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


def _every_thread(apply: Callable[[int], None], pid: int | None) -> tuple[int, str | None]:
    """``apply(tid)`` for every thread of the process: how many took it, and why the first
    refusal refused (None: none did; a thread that ended meanwhile is no refusal)."""
    granted = 0
    for tid in process_threads(pid):
        try:
            apply(tid)
            granted += 1
        except ProcessLookupError:
            continue
        except OSError as failure:
            return granted, failure.strerror
    return granted, None if granted else 'no thread left'


#: Added to a policy: the process's children start under SCHED_OTHER at niceness ≥ 0 (Linux).
RESET_ON_FORK = getattr(os, 'SCHED_RESET_ON_FORK', 0)


def request_realtime(priority: int, pid: int | None = None) -> PriorityResult:
    """Put every thread of the process under SCHED_FIFO at ``priority`` (1-99; 0 asks for
    nothing). Threads started afterwards inherit it from the thread that starts them;
    processes it starts do not (:data:`RESET_ON_FORK`)."""
    if priority == 0:
        return PriorityResult(0, False, 0, 'realtime_priority 0: normal scheduling')
    if not 1 <= priority <= 99:
        raise ValueError(f'realtime_priority {priority}: 0 (none) or 1-99')
    if not hasattr(os, 'sched_setscheduler'):
        return PriorityResult(priority, False, 0, 'this platform has no SCHED_FIFO: '
                              'running at normal priority')
    granted, why = _every_thread(
        lambda tid: os.sched_setscheduler(tid, os.SCHED_FIFO | RESET_ON_FORK,
                                          os.sched_param(priority)), pid)
    if why is not None:
        return PriorityResult(priority, False, granted, (
            f'cannot run under SCHED_FIFO priority {priority} ({why}): running at normal '
            f'priority; allow it with an rtprio limit for this user ({rtprio_hint()}) or '
            'set realtime_priority 0 to stop asking'))
    return PriorityResult(priority, True, granted,
                          f'SCHED_FIFO priority {priority} for {granted} threads')


def request_niceness(niceness: int, pid: int | None = None) -> PriorityResult:
    """Set every thread of the process to ``niceness`` (-20..19; 0 asks for nothing). Linux
    keeps a niceness per thread: threads started afterwards inherit it; processes it starts
    do not, when it is below 0 (:data:`RESET_ON_FORK`, on a thread still under SCHED_OTHER)."""
    if niceness == 0:
        return PriorityResult(0, False, 0, 'niceness 0: normal priority')
    if not -20 <= niceness <= 19:
        raise ValueError(f'niceness {niceness}: -20 to 19')
    granted, why = _every_thread(lambda tid: _set_niceness(tid, niceness), pid)
    if why is not None:
        return PriorityResult(niceness, False, granted, (
            f'cannot run at niceness {niceness} ({why}): running at normal priority; allow it '
            'with a nice limit for this user ("@realtime - nice -20" in '
            '/etc/security/limits.conf) or CAP_SYS_NICE, or set niceness 0 to stop asking'))
    return PriorityResult(niceness, True, granted, f'niceness {niceness} for {granted} threads')


def _set_niceness(tid: int, niceness: int) -> None:
    os.setpriority(os.PRIO_PROCESS, tid, niceness)
    if niceness < 0 and RESET_ON_FORK and os.sched_getscheduler(tid) == os.SCHED_OTHER:
        os.sched_setscheduler(tid, os.SCHED_OTHER | RESET_ON_FORK, os.sched_param(0))


def become_normal() -> None:
    """This process under SCHED_OTHER at niceness 0 or above, whatever its parent had: what a
    child that must be an ordinary process (a benchmark's busy loop) calls first. Lowering
    one's own priority is always allowed."""
    if hasattr(os, 'sched_setscheduler'):
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    if hasattr(os, 'getpriority') and os.getpriority(os.PRIO_PROCESS, 0) < 0:
        os.setpriority(os.PRIO_PROCESS, 0, 0)


def request_normal(pid: int | None = None) -> None:
    """Every thread of the process back under the normal scheduler (SCHED_OTHER)."""
    for tid in process_threads(pid):
        try:
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            os.setpriority(os.PRIO_PROCESS, tid, 0)
        except OSError:  # ended, or never was raised
            continue


def rtprio_hint() -> str:
    """Where real-time priority is granted on a Linux system, for the refusal message."""
    if Path('/etc/security/limits.conf').exists():
        return '"@realtime - rtprio 99" in /etc/security/limits.conf, the user in group ' \
            'realtime'
    return 'ulimit -r, or CAP_SYS_NICE'


def priority_specs(niceness: int, realtime_priority: int = 0) -> tuple:
    """The ``niceness`` and ``realtime_priority`` parameters of a node of the loop (its
    process asks for them at start, :func:`grasp_runtime.node_main.run_nodes`)."""
    from grasp_runtime.parameter_spec import ParameterSpec

    return (
        ParameterSpec(
            'niceness', niceness, 'the niceness (-20..19) this process asks for at start: '
            'below 0, a larger share of the CPU than other work (one log line says when the '
            'platform refuses); 0: as started. Several nodes in one process: the lowest',
            -20, 19, read_only=True),
        ParameterSpec(
            'realtime_priority', realtime_priority, 'SCHED_FIFO priority (1-99) this process '
            'asks for at start, ahead of every normal process; 0 (default): not asked. Give '
            'it to every process of the graph or to none: a real-time process waiting on a '
            'starved normal one stalls. Several nodes in one process: the highest', 0, 99,
            read_only=True),
    )
