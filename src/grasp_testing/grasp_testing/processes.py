"""Installed executables run as subprocesses, as ``ros2 run`` would start them.

Finding and stopping them is :mod:`grasp_runtime.processes` (shared with the demo); this
adds the ``--ros-args`` of a test's parameters and a fixture's bookkeeping.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
import os
from pathlib import Path
import signal
import subprocess
import time
from typing import Any

from grasp_runtime.processes import ChildProcess, ExecutableNotFoundError, installed_executable

__all__ = ['ExecutableNotFoundError', 'NodeProcess', 'NodeProcesses', 'installed_executable',
           'ros_arguments']


def _parameter_value(value: Any) -> str:
    """A value as ``--ros-args -p name:=value`` parses it (YAML)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_parameter_value(v) for v in value) + ']'
    return repr(value)


def ros_arguments(
    parameters: Mapping[str, Any] | None = None,
    params_files: Iterable[str | Path] = (),
    remappings: Mapping[str, str] | None = None,
    node_name: str | None = None,
) -> list[str]:
    """The ``--ros-args`` part of a command line."""
    args: list[str] = []
    if node_name:
        args += ['-r', f'__node:={node_name}']
    for source, target in (remappings or {}).items():
        args += ['-r', f'{source}:={target}']
    for params_file in params_files:
        args += ['--params-file', str(params_file)]
    for name, value in (parameters or {}).items():
        args += ['-p', f'{name}:={_parameter_value(value)}']
    return ['--ros-args', *args] if args else []


class NodeProcess(ChildProcess):
    """One installed executable running in its own process group (see ChildProcess).

    :meth:`stop` sends SIGINT (what Ctrl-C and launch send), then SIGTERM, then SIGKILL
    to the whole group, so nothing is left running even if the node ignores signals.
    """

    def __init__(
        self,
        command: Sequence[str | Path],
        log_path: Path,
        env: Mapping[str, str] | None = None,
        cwd: Path | None = None,
    ) -> None:
        # No code in the child before the executable: pytest runs executors in threads.
        super().__init__(Path(str(command[0])).name, command, log_path, env, cwd=cwd,
                         die_with_parent=False)

    def wait_for_output(self, text: str, timeout: float = 10.0) -> str:
        """Wait until the process printed ``text``; raise with its output if it did not."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            out = self.output()
            if text in out:
                return out
            if not self.running():
                break
            time.sleep(0.05)
        raise TimeoutError(
            f'{Path(self.command[0]).name} did not print {text!r} within {timeout} s '
            f'(exit code {self.process.poll()}); output:\n{self.output()[-4000:]}'
        )

    def stop(self, sigint_timeout: float = 5.0, sigterm_timeout: float = 3.0) -> int:
        """Stop the process and everything it started; return its exit code."""
        return super().stop(sigint_timeout, sigterm_timeout)

    def signal_until_exit(self, sig: signal.Signals = signal.SIGINT, interval: float = 0.005,
                          timeout: float = 20.0) -> tuple[int, int]:
        """Send ``sig`` to the process group every ``interval`` seconds until it exits.

        What a process that is shutting down gets from ``ros2 launch`` forwarding Ctrl-C, or
        from an impatient user: a signal at every moment of its shutdown. Returns (exit code,
        signals sent); raises TimeoutError (with the output) if it is still running.
        """
        deadline = time.monotonic() + timeout
        sent = 0
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                return self.process.returncode, sent
            self.signal_group(sig)
            sent += 1
            try:
                return self.process.wait(timeout=interval), sent
            except subprocess.TimeoutExpired:
                continue
        raise TimeoutError(f'{self.name} still running after {sent} {sig.name} in {timeout} s;'
                           f' output:\n{self.output()[-4000:]}')


class NodeProcesses:
    """Starts installed executables for a test and stops every one of them at the end."""

    def __init__(self, log_dir: Path, env: Mapping[str, str] | None = None) -> None:
        self.log_dir = Path(log_dir)
        self.env = dict(os.environ if env is None else env)
        self.started: list[NodeProcess] = []

    def start(
        self,
        package: str,
        executable: str,
        *arguments: str | Path,
        parameters: Mapping[str, Any] | None = None,
        params_files: Iterable[str | Path] = (),
        remappings: Mapping[str, str] | None = None,
        node_name: str | None = None,
        env: Mapping[str, str] | None = None,
    ) -> NodeProcess:
        """Start ``lib/<package>/<executable>`` with command-line arguments and ROS args."""
        path = installed_executable(package, executable)
        command = [
            path,
            *arguments,
            *ros_arguments(parameters, params_files, remappings, node_name),
        ]
        log_path = self.log_dir / f'{executable}-{len(self.started)}.log'
        process = NodeProcess(command, log_path, env={**self.env, **(env or {})})
        self.started.append(process)
        return process

    def stop_all(self) -> None:
        for process in reversed(self.started):
            process.stop()
