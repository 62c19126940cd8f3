"""Installed executables as child processes that are always stopped (no ROS here).

Each child runs in its own process group (a Ctrl-C at the terminal reaches only the demo,
which then stops the children in order) with its output in a log file. Stopping sends SIGINT
(what Ctrl-C and ``ros2 launch`` send: the nodes shut down cleanly, the driver vents, the
recorder closes its bag), then SIGTERM, then SIGKILL to the whole group.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import contextlib
import os
from pathlib import Path
import signal
import subprocess
import time


class ExecutableNotFoundError(FileNotFoundError):
    """The executable is not in any prefix of AMENT_PREFIX_PATH."""


def installed_executable(package: str, executable: str,
                         prefixes: Sequence[str] | None = None) -> Path:
    """``<prefix>/lib/<package>/<executable>``: what ``ros2 run package executable`` starts."""
    if prefixes is None:
        prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes:
        candidate = Path(prefix) / 'lib' / package / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    raise ExecutableNotFoundError(
        f'{package}/{executable} is not installed in AMENT_PREFIX_PATH ({len(prefixes)} '
        'prefixes): run `make build` and source install/setup.bash')


def _child_setup(niceness: int) -> Callable[[], None]:
    """What runs in the child before the executable: SIGTERM when the parent dies, even by
    SIGKILL (Linux; without it a demo killed outright would leave its graph running), and
    a lower CPU priority if asked."""

    def setup() -> None:
        with contextlib.suppress(Exception):
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM))
        if niceness:
            with contextlib.suppress(OSError):
                os.nice(niceness)

    return setup


_PR_SET_PDEATHSIG = 1


class ChildProcess:
    """One executable in its own process group, its output in ``log_path``."""

    def __init__(self, name: str, command: Sequence[str | Path], log_path: Path,
                 env: Mapping[str, str] | None = None, niceness: int = 0) -> None:
        self.name = name
        self.command = [str(c) for c in command]
        self.log_path = Path(log_path)
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, 'wb')  # noqa: SIM115  closed in stop()
        self.started = time.monotonic()
        try:
            self.process = subprocess.Popen(
                self.command, stdout=self._log, stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL, env=dict(os.environ if env is None else env),
                start_new_session=True, preexec_fn=_child_setup(niceness))
        except OSError:
            self._log.close()
            raise

    @property
    def pid(self) -> int:
        return self.process.pid

    def running(self) -> bool:
        return self.process.poll() is None

    def returncode(self) -> int | None:
        return self.process.poll()

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def cpu_seconds(self) -> float | None:
        """User + system CPU time the process has used so far (Linux /proc), None if gone."""
        try:
            fields = Path(f'/proc/{self.pid}/stat').read_text().rsplit(')', 1)[1].split()
            return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
        except (OSError, ValueError, IndexError):
            return None

    def signal_group(self, sig: signal.Signals) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.process.pid, sig)

    def stop(self, sigint_timeout: float = 8.0, sigterm_timeout: float = 3.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL to the group; the exit code."""
        for sig, timeout in ((signal.SIGINT, sigint_timeout), (signal.SIGTERM, sigterm_timeout)):
            if self.process.poll() is not None:
                break
            self.signal_group(sig)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                continue
        if self.process.poll() is None:
            self.signal_group(signal.SIGKILL)
            self.process.wait(timeout=5.0)
        self.signal_group(signal.SIGKILL)  # whatever it left behind in its group
        if not self._log.closed:
            self._log.close()
        return self.process.returncode


class ProcessGroup:
    """The children of one graph; :meth:`stop_all` stops them in a given order."""

    def __init__(self, log_dir: Path, env: Mapping[str, str] | None = None) -> None:
        self.log_dir = Path(log_dir)
        self.env = dict(os.environ if env is None else env)
        self.children: list[ChildProcess] = []

    def start(self, name: str, command: Sequence[str | Path], niceness: int = 0) -> ChildProcess:
        child = ChildProcess(name, command, self.log_dir / f'{name}.log', self.env, niceness)
        self.children.append(child)
        return child

    def get(self, name: str) -> ChildProcess | None:
        return next((c for c in self.children if c.name == name), None)

    def exited(self) -> list[ChildProcess]:
        """Children that ended on their own."""
        return [c for c in self.children if not c.running()]

    def stop_all(self, stages: Sequence[Sequence[str]] = ()) -> dict[str, int]:
        """Stop the children stage by stage (those of one stage together), then any not
        named in a stage; their exit codes by name."""
        codes: dict[str, int] = {}
        named = {name for stage in stages for name in stage}
        groups = [[c for c in self.children if c.name in stage] for stage in stages]
        groups.insert(len(groups) - 1 if groups else 0,
                      [c for c in self.children if c.name not in named])
        for group in groups:
            codes.update(stop_together(group))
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
