"""The demo's children: process groups stopped in stages (no ROS here).

Each child runs in its own process group (a Ctrl-C at the terminal reaches only the demo,
which then stops the children in order) with its output in a log file: see
:class:`grasp_runtime.processes.ChildProcess`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import os
from pathlib import Path
import signal
import time

from grasp_runtime.processes import ChildProcess, ExecutableNotFoundError, installed_executable

__all__ = ['ChildProcess', 'ExecutableNotFoundError', 'ProcessGroup', 'installed_executable',
           'stop_together']


class ProcessGroup:
    """The children of one graph; :meth:`stop_all` stops them in a given order."""

    def __init__(self, log_dir: Path, env: Mapping[str, str] | None = None) -> None:
        self.log_dir = Path(log_dir)
        self.env = dict(os.environ if env is None else env)
        self.children: list[ChildProcess] = []

    def start(self, name: str, command: Sequence[str | Path]) -> ChildProcess:
        """Start ``command`` (the plan's command line: ``nice`` in front where it asks)."""
        child = ChildProcess(name, command, self.log_dir / f'{name}.log', self.env)
        self.children.append(child)
        return child

    def get(self, name: str) -> ChildProcess | None:
        return next((c for c in self.children if c.name == name), None)

    def exited(self) -> list[ChildProcess]:
        """Children that ended on their own."""
        return [c for c in self.children if not c.running()]

    def stop_all(self, stages: Sequence[Sequence[str]] = (),
                 sigint_timeout: float = 8.0) -> dict[str, int]:
        """Stop the children stage by stage (those of one stage together), then any not
        named in a stage; their exit codes by name."""
        codes: dict[str, int] = {}
        named = {name for stage in stages for name in stage}
        groups = [[c for c in self.children if c.name in stage] for stage in stages]
        groups.insert(len(groups) - 1 if groups else 0,
                      [c for c in self.children if c.name not in named])
        for group in groups:
            codes.update(stop_together(group, sigint_timeout))
        return codes


def stop_together(children: Sequence[ChildProcess], sigint_timeout: float = 8.0,
                  sigterm_timeout: float = 3.0) -> dict[str, int]:
    """Stop several children at once (SIGINT to all, wait, SIGTERM, wait, SIGKILL)."""
    for sig, timeout in ((signal.SIGINT, sigint_timeout), (signal.SIGTERM, sigterm_timeout)):
        alive = [c for c in children if c.running()]
        for child in alive:
            child.signal_group(sig)
        deadline = time.monotonic() + timeout
        while any(c.running() for c in alive) and time.monotonic() < deadline:
            time.sleep(0.02)
    return {child.name: child.stop() for child in children}
