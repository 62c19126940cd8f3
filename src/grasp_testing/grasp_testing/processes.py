"""Installed executables run as subprocesses, as ``ros2 run`` would start them."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
import contextlib
import os
from pathlib import Path
import signal
import subprocess
import time
from typing import Any


class ExecutableNotFoundError(FileNotFoundError):
    """The executable is not in the sourced install space."""


def installed_executable(package: str, executable: str) -> Path:
    """Path of ``lib/<package>/<executable>`` in the sourced install space.

    This is what ``ros2 run package executable`` starts; it exists only after
    ``colcon build``.
    """
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes:
        candidate = Path(prefix) / 'lib' / package / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    raise ExecutableNotFoundError(
        f'{package}/{executable} is not installed in any prefix of AMENT_PREFIX_PATH '
        f'({len(prefixes)} searched); run `make build` and source install/setup.bash'
    )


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


class NodeProcess:
    """One installed executable running in its own process group.

    Output goes to a log file (a pipe that nobody reads would block the node).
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
        self.command = [str(c) for c in command]
        self.log_path = Path(log_path)
        self._log = open(self.log_path, 'wb')  # noqa: SIM115  closed in stop()
        self.process = subprocess.Popen(
            self.command,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=dict(os.environ if env is None else env),
            cwd=cwd,
            start_new_session=True,
        )

    @property
    def pid(self) -> int:
        return self.process.pid

    def running(self) -> bool:
        return self.process.poll() is None

    def output(self) -> str:
        """Everything the process printed so far."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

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

    def _signal_group(self, sig: signal.Signals) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.process.pid, sig)

    def stop(self, sigint_timeout: float = 5.0, sigterm_timeout: float = 3.0) -> int:
        """Stop the process and everything it started; return its exit code."""
        for sig, timeout in ((signal.SIGINT, sigint_timeout), (signal.SIGTERM, sigterm_timeout)):
            if self.process.poll() is not None:
                break
            self._signal_group(sig)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                continue
        if self.process.poll() is None:
            self._signal_group(signal.SIGKILL)
            self.process.wait(timeout=5.0)
        # Children that outlived their parent are still in the group.
        self._signal_group(signal.SIGKILL)
        if not self._log.closed:
            self._log.close()
        return self.process.returncode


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
