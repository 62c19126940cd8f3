"""The driver core with the sim backend and a stepped clock: safety without ROS."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fma_gripper_driver.backends.base import BackendError
from fma_gripper_driver.backends.sim import SimBackend
from fma_gripper_driver.driver_core import DriverConfig, DriverCore, LinkState
from fma_gripper_driver.emulator.board_model import BoardConfig
from fma_gripper_driver.pneumatics import PneumaticConfig
from fma_gripper_driver.protocol.flags import FLAG_WATCHDOG_VENTED
from grasp_common.chambers import CHAMBER_NAMES


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Recorder:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, message: str) -> None:
        self.lines.append(('info', message))

    def warning(self, message: str) -> None:
        self.lines.append(('warning', message))

    def error(self, message: str) -> None:
        self.lines.append(('error', message))


def _core(clock: Clock, tau: float = 0.15, **config) -> tuple[DriverCore, SimBackend, Recorder]:
    board = BoardConfig(pneumatics=PneumaticConfig(time_constant_s=tau))
    backend = SimBackend(board, clock=clock)
    log = Recorder()
    core = DriverCore(backend, DriverConfig(**config), logger=log)
    assert core.start(clock())
    return core, backend, log


def _run(core: DriverCore, clock: Clock, seconds: float, dt: float = 0.02, command=None) -> None:
    for _ in range(round(seconds / dt)):
        clock.now += dt
        if command is not None:
            core.handle_command(*command, clock.now)
        core.step(clock.now)


ALL = list(CHAMBER_NAMES)


def test_start_vents_the_board():
    clock = Clock()
    core, backend, _ = _core(clock)
    assert core.link is LinkState.READY
    assert backend.board.vent_commands == 1
    assert core.counts['vent_start-up'] == 1


@pytest.mark.parametrize('tau', [0.05, 0.3])
def test_sim_step_response_has_the_configured_time_constant(tau):
    """A set-point step at t0: the chambers follow p = P (1 - exp(-(t - t0) / tau))."""
    clock = Clock()
    board = BoardConfig(pneumatics=PneumaticConfig(time_constant_s=tau))
    backend = SimBackend(board, clock=clock)
    backend.connect()
    clock.now = 1.0
    backend.send_setpoints(np.full(9, 100_000.0))
    for _ in range(round(3 * tau / 0.01)):
        clock.now += 0.01
        backend.send_setpoints(np.full(9, 100_000.0))  # keeps the watchdog fed
        pressure = backend.read_state().pressures_pa
        expected = 100_000.0 * (1 - math.exp(-(clock.now - 1.0) / tau))
        assert pressure == pytest.approx(np.full(9, expected), rel=1e-6)
    # one time constant after a fresh step: 63.2 % of it
    backend.vent(0.0)
    clock.now += 2.0
    backend.send_setpoints(np.zeros(9))
    start = clock.now
    backend.send_setpoints(np.full(9, 100_000.0))
    clock.now = start + tau
    assert backend.read_state().pressures_pa[0] == pytest.approx(63_212.1, rel=1e-4)


def test_setpoints_are_clamped_and_rate_limited():
    clock = Clock()
    core, backend, _ = _core(clock, max_pressure_pa=200_000.0, max_rate_pa_per_s=100_000.0)
    command = (['finger1_a', 'finger2_a'], [999_999.0, -50.0])
    core.handle_command(*command, clock.now)
    assert core.counts['clamped_values'] == 2
    assert core.target[0] == 200_000.0 and core.target[3] == 0.0
    _run(core, clock, 0.5, command=command)
    assert backend.board.setpoints[0] == pytest.approx(50_000.0, abs=2_100.0)
    _run(core, clock, 2.0, command=command)
    assert backend.board.setpoints[0] == pytest.approx(200_000.0)


def test_board_limit_below_the_parameter_wins():
    clock = Clock()
    board = BoardConfig(max_setpoint_pa=120_000)
    core = DriverCore(SimBackend(board, clock=clock), DriverConfig(max_pressure_pa=250_000.0))
    core.start(0.0)
    assert core.effective_max_pa == 120_000.0
    core.handle_command(['finger1_a'], [200_000.0], 0.0)
    assert core.target[0] == 120_000.0


def test_bad_commands_are_counted_and_logged_once_without_raising():
    clock = Clock()
    core, _, log = _core(clock)
    core.handle_command(['finger1_a'], [10_000.0], 0.0)
    for _ in range(5):
        assert not core.handle_command(['finger1_a'], [float('nan')], 0.1)
    assert not core.handle_command(['thumb'], [1.0], 0.2)
    assert core.counts['rejected_commands'] == 6
    warnings = [m for level, m in log.lines if level == 'warning']
    assert warnings == [
        "rejected command: pressure for 'finger1_a' is nan (must be finite)",
        "rejected command: unknown chamber name 'thumb' (expected some of "
        + ', '.join(CHAMBER_NAMES) + ')',
    ]
    assert core.target[0] == 10_000.0  # the last good command still stands


def test_alternating_bad_commands_are_logged_once_per_kind_per_5_s():
    """Issue 15: two bad names and a NaN taking turns every 0.28 s were each logged (the
    filter kept only the last message text); now one line per kind of rejection per 5 s."""
    clock = Clock()
    core, _, log = _core(clock)
    bad = [(['finger4_a'], [1000.0]), (['finger5_b'], [1000.0]), (['finger1_a'], [math.nan])]
    sent = 0
    while clock.now < 6.0:
        core.handle_command(*bad[sent % len(bad)], clock.now)
        sent += 1
        clock.now += 0.28
    assert core.counts['rejected_commands'] == sent == 22
    warnings = [m for level, m in log.lines if level == 'warning']
    assert [w.split(':')[1].strip().split(' ')[0] for w in warnings] == [
        'unknown', 'pressure', 'unknown', 'pressure']
    assert warnings[0].startswith("rejected command: unknown chamber name 'finger4_a'")
    assert warnings[2].startswith("rejected command: unknown chamber name 'finger4_a'")  # 5.04 s
    assert warnings[2].endswith('(and 11 more like it in the last 5.0 s, not logged)')
    assert warnings[3].endswith('(and 5 more like it in the last 5.0 s, not logged)')
    assert core.diagnostics(clock.now).counts['suppressed_log_lines'] == 18


def test_command_timeout_vents_until_the_next_command():
    clock = Clock()
    core, backend, _ = _core(clock, command_timeout_s=0.5, max_rate_pa_per_s=1e9)
    core.handle_command(ALL, [80_000.0] * 9, clock.now)
    _run(core, clock, 0.4)
    assert backend.board.setpoints[0] == 80_000.0
    _run(core, clock, 0.2)
    assert core.counts['command_timeouts'] == 1
    assert backend.board.vented and not backend.board.setpoints.any()
    assert core.holding_vented == 'command timeout'
    _run(core, clock, 1.0)
    assert core.counts['command_timeouts'] == 1  # once, not every cycle
    core.handle_command(ALL, [30_000.0] * 9, clock.now)
    _run(core, clock, 0.1)
    assert backend.board.setpoints[0] == 30_000.0


def test_the_command_timeout_runs_on_the_command_clock_and_the_link_on_steady_time():
    """use_sim_time: a paused /clock holds a fresh command however long (the board link is
    kept alive on steady time meanwhile); sim time moving on trips the timeout."""
    clock, ros = Clock(), Clock()
    ros.now = 100.0
    board = BoardConfig(pneumatics=PneumaticConfig(time_constant_s=0.05))
    backend = SimBackend(board, clock=clock)
    core = DriverCore(backend, DriverConfig(command_timeout_s=0.5, max_rate_pa_per_s=1e9),
                      command_clock=ros)
    assert core.start(clock.now)
    assert core.handle_command(ALL, [70_000.0] * 9, clock.now)
    _run(core, clock, 5.0)  # ten timeouts of steady time, sim time paused
    assert core.counts['command_timeouts'] == 0 and core.link is LinkState.READY
    assert backend.board.setpoints[0] == 70_000.0 and backend.board.watchdog_trips == 0
    ros.now += 0.4
    _run(core, clock, 0.1)
    assert core.counts['command_timeouts'] == 0
    ros.now += 0.2  # 0.6 s of sim time since the command
    _run(core, clock, 0.04)
    assert core.counts['command_timeouts'] == 1 and core.holding_vented == 'command timeout'
    assert not backend.board.setpoints.any()


def test_no_command_clock_yet_ignores_commands_and_a_jump_back_vents():
    clock, log = Clock(), Recorder()
    ros: list[float | None] = [None]
    core = DriverCore(SimBackend(BoardConfig(), clock=clock), DriverConfig(), logger=log,
                      command_clock=lambda: ros[0])
    core.start(clock.now)
    assert not core.handle_command(ALL, [50_000.0] * 9, clock.now)  # no /clock yet
    assert core.counts['ignored_commands'] == 1 and not core.target.any()
    assert ('warning', 'command ignored: no ROS time yet (use_sim_time: waiting for /clock); '
            'holding vented') in log.lines
    ros[0] = 30.0
    assert core.handle_command(ALL, [50_000.0] * 9, clock.now)
    ros[0] = 2.0  # the bag started again
    _run(core, clock, 0.04)
    assert core.counts['command_timeouts'] == 1 and not core.target.any()
    assert ('warning', 'ROS time jumped back by 28.000 s since the last command: venting until '
            'the next one') in log.lines


def test_a_command_stamped_longer_ago_than_the_timeout_is_ignored_and_counted():
    clock = Clock()
    core, backend, log = _core(clock, command_timeout_s=1.0, max_rate_pa_per_s=1e9)
    clock.now = 10.0
    assert not core.handle_command(ALL, [80_000.0] * 9, clock.now, stamp_s=8.9)
    assert not core.handle_command(ALL, [80_000.0] * 9, clock.now, stamp_s=8.5)
    _run(core, clock, 0.1)
    assert not core.target.any() and not backend.board.setpoints.any()
    assert core.counts['stale_commands'] == 2 and core.counts['accepted_commands'] == 0
    assert core.holding_vented == 'start-up'  # still waiting for a command it can take
    warnings = [text for level, text in log.lines if level == 'warning']
    assert warnings == ['command ignored: its stamp is 1.100 s old, more than command_timeout '
                        '(1 s): delivered late (queued while a link was down?); the previous '
                        'command stands and its time-out runs on']  # once per 5 s
    snapshot = core.diagnostics(clock.now)
    assert snapshot.counts['stale_commands'] == 2
    assert snapshot.last_ignored.startswith('its stamp is 1.500 s old')
    assert core.handle_command(ALL, [80_000.0] * 9, clock.now, stamp_s=clock.now - 0.9)
    _run(core, clock, 0.1)
    assert backend.board.setpoints[0] == 80_000.0


def test_commands_queued_during_a_cut_link_do_not_inflate_again():
    """The supervisor's last commands, queued by reliable QoS while the network was down,
    arrive in a burst when it comes back: the driver has vented on its time-out and stays
    vented; the first fresh command is taken."""
    clock = Clock()
    core, backend, _ = _core(clock, command_timeout_s=1.0, max_rate_pa_per_s=1e9)
    for _ in range(50):  # 1 s of commands at 50 Hz, each with the stamp of its frame
        core.handle_command(ALL, [90_000.0] * 9, clock.now, stamp_s=clock.now - 0.02)
        _run(core, clock, 0.02)
    assert backend.board.setpoints[0] == 90_000.0
    cut_at = clock.now
    _run(core, clock, 3.0)  # the link is down: no command arrives
    assert core.counts['command_timeouts'] == 1 and not backend.board.setpoints.any()
    # back: keep-alives re-sent during the cut (their frame's stamp), then the last frames
    queued = [cut_at - 0.02] * 5 + [cut_at - 0.02 + 0.2 * k for k in range(1, 5)]
    for stamp in queued:
        assert not core.handle_command(ALL, [90_000.0] * 9, clock.now, stamp_s=stamp)
    _run(core, clock, 0.5)
    assert core.counts['stale_commands'] == len(queued)
    assert not core.target.any() and not backend.board.setpoints.any()
    assert core.holding_vented == 'command timeout'
    assert core.handle_command(ALL, [20_000.0] * 9, clock.now, stamp_s=clock.now - 0.03)
    _run(core, clock, 0.1)
    assert backend.board.setpoints[0] == 20_000.0


def test_stale_commands_do_not_hold_off_the_timeout():
    clock = Clock()
    core, backend, _ = _core(clock, command_timeout_s=0.5, max_rate_pa_per_s=1e9)
    clock.now = 2.0
    assert core.handle_command(ALL, [60_000.0] * 9, clock.now, stamp_s=clock.now)
    for _ in range(30):  # 0.6 s of late commands, stamped before the fresh one
        clock.now += 0.02
        assert not core.handle_command(ALL, [60_000.0] * 9, clock.now, stamp_s=1.4)
        core.step(clock.now)
    assert core.counts['command_timeouts'] == 1 and not backend.board.setpoints.any()


def test_a_command_stamped_in_the_future_is_ignored():
    clock = Clock()
    core, _, _ = _core(clock, command_timeout_s=1.0)
    clock.now = 5.0
    assert not core.handle_command(ALL, [10_000.0] * 9, clock.now, stamp_s=6.5)
    assert core.counts['future_commands'] == 1
    assert 'in the future' in core.last_ignored
    assert core.handle_command(ALL, [10_000.0] * 9, clock.now, stamp_s=5.9)  # within 1 s


def test_an_unstamped_command_is_taken_and_counted():
    clock = Clock()
    core, _, _ = _core(clock)
    clock.now = 1000.0
    assert core.handle_command(ALL, [10_000.0] * 9, clock.now)
    assert core.counts['unstamped_commands'] == 1 and core.counts['stale_commands'] == 0


def test_the_stamp_age_is_measured_on_the_stamp_clock():
    """Stamps are made on the ROS clock (epoch seconds, or /clock with use_sim_time), not
    on the steady clock the board runs on: the node gives that clock, and with use_sim_time
    it is also the time-out's clock, so a paused replay does not age its commands."""
    clock = Clock()
    ros = Clock()
    ros.now = 1_700_000_000.0
    core = DriverCore(SimBackend(BoardConfig(), clock=clock), DriverConfig(command_timeout_s=1.0),
                      command_clock=ros, stamp_clock=ros)
    assert core.start(clock.now)
    clock.now = 12.0  # steady time says nothing about stamps
    assert core.handle_command(ALL, [10_000.0] * 9, clock.now, stamp_s=ros.now - 0.5)
    assert not core.handle_command(ALL, [10_000.0] * 9, clock.now, stamp_s=ros.now - 1.5)
    clock.now += 30.0  # a paused /clock: thirty seconds of steady time, no sim time
    assert core.handle_command(ALL, [10_000.0] * 9, clock.now, stamp_s=ros.now - 0.5)
    assert core.counts['stale_commands'] == 1 and core.counts['accepted_commands'] == 2


def test_disable_vents_and_holds_vented():
    clock = Clock()
    core, backend, _ = _core(clock, max_rate_pa_per_s=1e9)
    core.handle_command(ALL, [50_000.0] * 9, 0.0)
    _run(core, clock, 0.1)
    assert core.set_enabled(False, clock.now)
    assert backend.board.vented
    assert not core.handle_command(ALL, [50_000.0] * 9, clock.now)
    _run(core, clock, 0.1)
    assert not backend.board.setpoints.any()
    core.set_enabled(True, clock.now)
    assert core.handle_command(ALL, [50_000.0] * 9, clock.now)


def test_activity_says_what_happens_to_commands():
    """Enabled again but not yet commanded is vented and accepting, not 'disabled'."""
    clock = Clock()
    core, _, _ = _core(clock)
    assert core.activity() == 'vented (start-up), accepting commands: waiting for one'
    core.handle_command(ALL, [50_000.0] * 9, clock.now)
    assert core.activity() == 'accepting commands'
    core.set_enabled(False, clock.now)
    assert core.activity() == 'disabled: holding vented, commands ignored until fma/enable true'
    core.set_enabled(True, clock.now)
    assert core.activity() == 'vented (re-enabled), accepting commands: waiting for one'
    assert core.diagnostics(clock.now).activity == core.activity()
    core.set_enabled(True, clock.now)  # enabling twice changes nothing
    assert core.holding_vented == 're-enabled'
    core.vent('vent service', clock.now)
    assert core.activity() == 'vented (vent service), accepting commands: waiting for one'


def test_a_stalled_loop_trips_the_sim_board_watchdog_and_the_core_holds_vented():
    clock = Clock()
    core, backend, _ = _core(clock, max_rate_pa_per_s=1e9, command_timeout_s=5.0)
    command = (ALL, [60_000.0] * 9)
    _run(core, clock, 0.3, command=command)
    clock.now += 0.7  # nobody calls the backend for 700 ms
    core.step(clock.now)
    assert backend.board.watchdog_trips == 1
    assert core.counts['board_watchdog_trips'] == 1
    assert core.holding_vented == 'board watchdog'
    assert not core.target.any()
    assert core.fresh_state(clock.now).flags & FLAG_WATCHDOG_VENTED


def test_shutdown_vents_and_is_idempotent():
    clock = Clock()
    core, backend, _ = _core(clock, max_rate_pa_per_s=1e9)
    core.handle_command(ALL, [50_000.0] * 9, 0.0)
    _run(core, clock, 0.1)
    vents = backend.board.vent_commands
    assert core.shutdown()
    assert backend.board.vent_commands == vents + 1
    assert core.link is LinkState.CLOSED
    assert core.shutdown()
    assert backend.board.vent_commands == vents + 1


def test_an_exception_vents():
    clock = Clock()
    core, backend, _ = _core(clock, max_rate_pa_per_s=1e9)
    core.handle_command(ALL, [50_000.0] * 9, 0.0)
    _run(core, clock, 0.1)
    core.fault(RuntimeError('boom'), clock.now)
    assert backend.board.vented
    assert core.counts['exceptions'] == 1
    assert 'RuntimeError: boom' in core.last_error


class FlakyBackend(SimBackend):
    """A sim board whose link can be broken and whose connects can be refused."""

    def __init__(self, clock) -> None:
        super().__init__(clock=clock)
        self.refuse = 0
        self.events: list[str] = []

    def connect(self):
        if self.refuse:
            self.refuse -= 1
            self.events.append('refused')
            raise BackendError('cable unplugged')
        self.events.append('connect')
        return super().connect()

    def vent(self, timeout):
        self.events.append('vent')
        return super().vent(timeout)

    def send_setpoints(self, pressures_pa):
        if self.lost_reason() is None:
            self.events.append('set')
        super().send_setpoints(pressures_pa)

    def close(self):
        self.events.append('close')
        super().close()


def test_lost_link_vents_reconnects_with_backoff_and_vents_first():
    clock = Clock()
    backend = FlakyBackend(clock)
    core = DriverCore(backend, DriverConfig(reconnect_min_s=0.2, reconnect_max_s=1.0))
    core.start(0.0)
    command = (ALL, [40_000.0] * 9)
    _run(core, clock, 0.2, command=command)
    backend.refuse = 3
    backend.events.clear()
    backend._mark_lost('unplugged')
    detected = clock.now + 0.02  # by the next step
    attempts = []
    for _ in range(200):  # 4 s
        clock.now += 0.02
        before = len(backend.events)
        link_before = core.link
        accepted = core.handle_command(*command, clock.now)
        if link_before is LinkState.DISCONNECTED:
            assert not accepted
        core.step(clock.now)
        if len(backend.events) > before and backend.events[before] in ('refused', 'connect'):
            attempts.append(clock.now)
    assert backend.events[:2] == ['vent', 'close']  # best-effort vent, then close
    # back-off 0.2, 0.4, 0.8, 1.0 (capped) between attempts
    gaps = np.diff([detected, *attempts])
    assert gaps[:4] == pytest.approx([0.2, 0.4, 0.8, 1.0], abs=0.03)
    assert core.link is LinkState.READY
    after = backend.events[backend.events.index('connect') :]
    assert after[:2] == ['connect', 'vent']  # vent before anything else
    assert core.counts['link_lost'] == 1
    assert core.counts['vent_reconnect'] == 1


def test_commands_are_not_replayed_after_a_reconnect():
    clock = Clock()
    backend = FlakyBackend(clock)
    core = DriverCore(backend, DriverConfig(reconnect_min_s=0.1, max_rate_pa_per_s=1e9))
    core.start(0.0)
    core.handle_command(ALL, [40_000.0] * 9, 0.0)
    _run(core, clock, 0.1)
    backend._mark_lost('unplugged')
    _run(core, clock, 0.5)
    assert core.link is LinkState.READY
    assert not core.target.any()
    assert not backend.board.setpoints.any()


def test_invalid_configuration_is_refused():
    with pytest.raises(ValueError, match='max_pressure_pa'):
        DriverConfig(max_pressure_pa=0.0).validate()
    with pytest.raises(ValueError, match='reconnect_max_s'):
        DriverConfig(reconnect_min_s=2.0, reconnect_max_s=1.0).validate()


def test_a_board_over_pressure_trip_makes_the_core_hold_vented():
    clock = Clock()
    core, backend, log = _core(clock, max_rate_pa_per_s=1e9, command_timeout_s=10.0)
    backend.board.stuck_open[2] = True  # this valve fills to the supply whatever it is told
    core.handle_command(ALL, [10_000.0] * 9, clock.now)
    _run(core, clock, 1.5)
    assert backend.board.over_pressure_trips == 1  # once: nothing re-inflates it
    assert core.counts['board_over_pressure_trips'] == 1
    assert core.holding_vented == 'board over-pressure'
    assert not core.target.any() and not backend.board.setpoints.any()
    assert backend.board.pressures(clock.now).max() == 0.0
    assert ('error', 'the board reports over-pressure and vented: holding vented') in log.lines
