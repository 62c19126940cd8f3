"""The installed executables, started as ``ros2 run`` would: signals, watchdog, end to end."""

from __future__ import annotations

from collections.abc import Iterator
import os
from pathlib import Path
import select
import signal
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from sensor_msgs.msg import JointState

from fma_gripper_driver.protocol.serial import InfoRequest, Vent
from grasp_testing.processes import installed_executable

pytestmark = pytest.mark.integration


def _command(name: str, pressure: float) -> JointState:
    return JointState(name=[name], effort=[pressure])


def _drive(publisher, message, until, timeout: float = 15.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        publisher.publish(message)
        value = until()
        if value:
            return value
        time.sleep(0.05)
    raise TimeoutError(f'condition not met within {timeout} s')


def _values(array: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in array.status[0].values}


class BoardProcess:
    """fake_valve_board with a pipe to its stdin (run-time misbehaviour) and its stdout."""

    def __init__(self, arguments: list[str], log: Path) -> None:
        self._log = open(log, 'wb')  # noqa: SIM115  closed in stop()
        self.log_path = log
        self.process = subprocess.Popen(
            [str(installed_executable('fma_gripper_driver', 'fake_valve_board')), *arguments],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._log,
            start_new_session=True,
        )

    def read_line(self, timeout: float = 10.0) -> str:
        deadline = time.monotonic() + timeout
        line = b''
        while not line.endswith(b'\n'):
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self.process.poll() is not None:
                raise TimeoutError(f'no line from fake_valve_board; got {line!r}')
            ready, _, _ = select.select([self.process.stdout], [], [], remaining)
            if ready:
                line += os.read(self.process.stdout.fileno(), 1)
        return line.decode().strip()

    def tell(self, command: str) -> None:
        self.process.stdin.write(command.encode() + b'\n')
        self.process.stdin.flush()

    def stop(self) -> int:
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=5.0)
        self._log.close()
        return self.process.returncode


@pytest.fixture
def board_process(tmp_path) -> Iterator:
    started: list[BoardProcess] = []

    def start(*arguments: str) -> BoardProcess:
        board = BoardProcess(list(arguments), tmp_path / f'fake_valve_board-{len(started)}.log')
        started.append(board)
        return board

    yield start
    for board in started:
        board.stop()


def test_driver_and_fake_board_processes_end_to_end_with_a_replug(
    board_process, node_processes, ros_graph, tmp_path
):
    link = tmp_path / 'board'
    board = board_process('--link', str(link))
    assert board.read_line() == str(link)
    assert link.is_symlink() and os.readlink(link).startswith('/dev/pts/')
    states = ros_graph.record(JointState, '/fma/state')
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    driver = node_processes.start(
        'fma_gripper_driver',
        'driver',
        parameters={'backend': 'serial', 'port': str(link), 'reconnect_backoff_min': 0.1},
    )
    states.wait_for(1, timeout=20.0)
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher, timeout=10.0)
    command = _command('finger2_c', 60_000.0)
    _drive(publisher, command, lambda: states.messages[-1].effort[5] > 55_000.0)

    board.tell('disconnect 0.5')  # unplug for half a second
    found = diagnostics.wait_for(
        1,
        timeout=10.0,
        predicate=lambda m: _values(m).get('link_lost') == '1'
        and _values(m)['link_state'] == 'ready',
    )
    assert _values(found[-1]).get('vent_reconnect') == '1'
    # after the replug the chambers were vented and the old command is not replayed ...
    count = len(states.messages)
    states.wait_for(count + 1, timeout=5.0, predicate=lambda m: m.effort[5] < 1000.0)
    # ... and new commands are accepted again
    _drive(publisher, command, lambda: states.messages[-1].effort[5] > 55_000.0)
    assert driver.stop() == 0
    assert 'shutdown: board vented' in driver.output()
    assert ROSOUT_AFTER_SHUTDOWN not in driver.output()


ROSOUT_AFTER_SHUTDOWN = 'Failed to publish log message to rosout'


@pytest.mark.parametrize('how', ['SIGTERM', 'SIGINT', 'SIGINT twice', 'SIGINT repeatedly'])
def test_a_signal_vents_the_board_before_the_process_exits(
    pty_board, node_processes, ros_graph, how
):
    """Also when more signals follow during the shutdown (ros2 launch without a terminal
    forwards Ctrl-C, so every node gets SIGINT twice): they used to interrupt the vent with a
    KeyboardInterrupt (exit -2). And its log lines go out while the context is valid."""
    board = pty_board()
    driver = node_processes.start(
        'fma_gripper_driver', 'driver', parameters={'backend': 'serial', 'port': board.port}
    )
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher, timeout=20.0)
    core = board.emulator.core
    _drive(publisher, _command('finger1_a', 80_000.0), lambda: core.setpoints[0] == 80_000.0)
    vents = core.vent_commands
    if how == 'SIGINT repeatedly':
        code, sent = driver.signal_until_exit(signal.SIGINT)
        assert sent >= 2
    else:
        os.kill(driver.pid, signal.SIGTERM if how == 'SIGTERM' else signal.SIGINT)
        if how == 'SIGINT twice':
            time.sleep(0.01)
            os.kill(driver.pid, signal.SIGINT)
        code = driver.process.wait(timeout=10.0)
    output = driver.output()
    assert code == 0, output
    # right after the exit: the board got a VENT from the driver, not from its own watchdog
    assert isinstance(board.emulator.received[-1], Vent)
    assert core.vent_commands == vents + 1
    assert core.vented and not core.watchdog_tripped
    assert 'shutdown: board vented' in output
    assert ROSOUT_AFTER_SHUTDOWN not in output and 'Traceback' not in output


def test_a_killed_driver_is_caught_by_the_board_watchdog(pty_board, node_processes, ros_graph):
    board = pty_board()
    driver = node_processes.start(
        'fma_gripper_driver', 'driver', parameters={'backend': 'serial', 'port': board.port}
    )
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher, timeout=20.0)
    core = board.emulator.core
    _drive(publisher, _command('finger3_b', 80_000.0), lambda: core.setpoints[7] == 80_000.0)
    vents = core.vent_commands
    os.kill(driver.pid, signal.SIGKILL)
    driver.process.wait(timeout=10.0)
    killed = time.monotonic()
    while not core.watchdog_tripped and time.monotonic() - killed < 2.0:
        time.sleep(0.01)
    assert core.watchdog_tripped and core.vented
    assert core.vent_commands == vents  # nobody sent a VENT: the board did it alone
    assert isinstance(board.emulator.received[0], InfoRequest)


def test_alternating_bad_commands_are_logged_once_per_kind_per_5_s(node_processes, ros_graph):
    """Issue 15: bad commands of three kinds taking turns every 50 ms (two unknown names, a
    NaN, a length mismatch) were each logged; now the first of each kind is, and 5 s later
    one line per kind with the number not logged."""
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    driver = node_processes.start('fma_gripper_driver', 'driver',
                                  parameters={'backend': 'sim', 'diagnostics_rate': 10.0})
    publisher = ros_graph.publisher(JointState, '/fma/command')
    ros_graph.wait_for_subscribers(publisher, timeout=20.0)
    bad = [_command('finger4_a', 1000.0), _command('finger1_a', float('nan')),
           _command('finger5_b', 1000.0), JointState(name=['finger1_a'], effort=[])]
    started = time.monotonic()
    sent = 0
    while time.monotonic() - started < 3.0:
        publisher.publish(bad[sent % len(bad)])
        sent += 1
        time.sleep(0.05)

    def rejections() -> list[str]:
        return [line for line in driver.output().splitlines() if 'rejected command:' in line]

    diagnostics.wait_for(1, timeout=5.0,
                         predicate=lambda m: _values(m).get('rejected_commands') == str(sent))
    lines = rejections()
    assert len(lines) == 3, lines  # one per kind, not one per command or per text
    assert "unknown chamber name 'finger4_a'" in lines[0]
    assert 'is nan (must be finite)' in lines[1]
    assert 'command has 1 names but 0 effort values' in lines[2]
    # Past the 5 s of the first lines, by the stamp the driver logged the first one with (its
    # first commands may come in a burst, well after the first was sent).
    first_logged = float(lines[0].split('[')[2].split(']')[0])
    while time.time() < first_logged + 5.3:
        time.sleep(0.05)
    publisher.publish(bad[2])
    deadline = time.monotonic() + 5.0
    while len(rejections()) < 4 and time.monotonic() < deadline:
        time.sleep(0.05)
    lines = rejections()
    assert len(lines) == 4, lines
    held = sum(1 for i in range(sent) if i % 4 in (0, 2)) - 1  # unknown names after the first
    assert "unknown chamber name 'finger5_b'" in lines[3]
    assert f'(and {held} more like it in the last ' in lines[3]


def test_fake_board_stops_cleanly_however_many_signals_come(board_process):
    """SIGINT after SIGINT while it stops (ros2 launch forwards Ctrl-C): it used to die of one
    that came while the interpreter exited (exit -2)."""
    board = board_process()
    assert board.read_line().startswith('/dev/pts/')
    deadline = time.monotonic() + 15.0
    sent = 0
    while board.process.poll() is None and time.monotonic() < deadline:
        os.killpg(board.process.pid, signal.SIGINT)
        sent += 1
        time.sleep(0.005)
    assert board.process.wait(timeout=5.0) == 0
    assert sent >= 2
    assert 'fake_valve_board: stopped;' in board.log_path.read_text()


def test_a_wrong_parameter_stops_the_driver_with_one_clear_error(node_processes):
    driver = node_processes.start('fma_gripper_driver', 'driver', parameters={'backend': 'seral'})
    assert driver.process.wait(timeout=20.0) == 2
    output = driver.output()
    refusal = "backend must be one of sim, serial, can, got 'seral'"
    assert f"cannot start: parameter 'backend': {refusal}" in output
    assert 'Traceback' not in output


def test_fake_board_on_a_virtual_can_bus_and_bad_options(board_process):
    board = board_process('--can-interface', 'virtual', '--can-channel', 'cli', '--duration', '0.3')
    assert board.read_line() == 'can:virtual:cli'
    assert board.process.wait(timeout=10.0) == 0
    bad = board_process('--drop-acks', '2')
    assert bad.process.wait(timeout=10.0) == 2
    bad.stop()
    assert 'not a probability' in bad.log_path.read_text()
