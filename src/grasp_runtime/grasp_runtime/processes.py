"""Installed executables as child processes that are always stopped (no ROS here).

What ``ros2 run`` starts is ``<prefix>/lib/<package>/<executable>``
(:func:`installed_executable`). A :class:`ChildProcess` runs one in its own process group,
so that stopping it (SIGINT, what Ctrl-C and ``ros2 launch`` send: the nodes shut down
cleanly, the driver vents, the recorder closes its bag; then SIGTERM; then SIGKILL) reaches
everything it started. The demo's process groups and the test harness both use it.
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
    """One executable in its own process group, its output in ``log_path``.

    Its output goes to a file (a pipe that nobody reads would block the node). With
    ``die_with_parent`` (the default) it gets SIGTERM when this process dies; that runs code
    in the child before the executable, which Python warns is unsafe in a parent with
    threads: the test harness, whose executors run in threads, turns it off.
    """

    def __init__(self, name: str, command: Sequence[str | Path], log_path: Path,
                 env: Mapping[str, str] | None = None, niceness: int = 0,
                 cwd: Path | None = None, die_with_parent: bool = True) -> None:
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
                cwd=cwd, start_new_session=True,
                preexec_fn=_child_setup(niceness) if die_with_parent or niceness else None)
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
