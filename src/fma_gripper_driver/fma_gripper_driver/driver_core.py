"""The driver's logic, without ROS: commands in, safe set-points out, the link kept alive.

``DriverCore`` owns one :class:`~fma_gripper_driver.backends.Backend` and decides everything
that matters for safety:

* vent at start-up, on shutdown, on a lost link, on a command timeout, when disabled, when
  the board reports a watchdog or over-pressure trip, and when the shell reports an exception;
* clamp every set-point to ``[0, min(max_pressure_pa, board max)]`` and rate-limit it;
* reject malformed commands (a count each; a log line per kind of rejection at most every
  5 s, saying how many were not logged) without ever raising;
* on a lost link: best-effort vent, close, reconnect with exponential back-off, vent first,
  and only then accept commands again (commands that arrive meanwhile are dropped, not
  replayed).

The ROS node calls :meth:`step` from a timer and translates messages; time is passed in.

Two clocks. ``now`` (every method's argument) is steady time: the link to the board, its
heartbeat, the link time-out, the reconnection back-off and the rate limiter are about the
physical board and run on it whatever ROS time does. The command time-out ("no command for
``command_timeout_s`` → vent") is about the publisher of the commands, which lives in ROS
time: it runs on ``command_clock`` (the node gives its ROS clock, which follows
``use_sim_time``; without one, on ``now``). A command clock that does not run yet (None:
``use_sim_time`` before the first ``/clock``) makes commands be ignored; one that jumps back
vents, as a time-out does.

Stale commands. A command carries the stamp of the camera frame that caused it. One whose
stamp is older than ``command_timeout_s`` (or that far in the future) is ignored, counted
(``stale_commands``, ``future_commands``) and logged once per kind every 5 s: it is a command
the driver would already have timed out, delivered late, such as the reliable messages queued
while the network link to the supervisor was down, and it must not inflate anything again.
The age is measured on ``stamp_clock``, the clock the stamps are made on: the node's ROS clock
(system time, or ``/clock`` with ``use_sim_time``, where it is also the time-out's clock);
without one, on the command clock. A command without a stamp (0, as ``ros2 topic pub`` sends
it) has no age and is taken as before (``unstamped_commands``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
import enum
import logging
from typing import Protocol

import numpy as np

from fma_gripper_driver.backends.base import (
    Backend,
    BackendError,
    BoardInfo,
    BoardState,
    LinkLostError,
)
from fma_gripper_driver.chambers import CommandError, apply_command
from fma_gripper_driver.protocol.flags import (
    FLAG_OVER_PRESSURE,
    FLAG_SUPPLY_LOW,
    FLAG_WATCHDOG_VENTED,
)
from fma_gripper_driver.safety import CommandTimeout, RateLimiter, clamp_setpoints
from grasp_common.chambers import CHAMBER_COUNT
from grasp_common.log_throttle import LogThrottle

MAX_STEP_S = 0.1  # a stalled loop must not turn into one big set-point jump


class Logger(Protocol):
    def info(self, message: str) -> object: ...
    def warning(self, message: str) -> object: ...
    def error(self, message: str) -> object: ...


class LinkState(enum.Enum):
    DISCONNECTED = 'disconnected'  # not connected, waiting for the next attempt
    READY = 'ready'  # connected and vented: commands are accepted
    CLOSED = 'closed'  # shut down


@dataclass
class DriverConfig:
    max_pressure_pa: float = 250_000.0
    command_timeout_s: float = 1.0
    max_rate_pa_per_s: float = 500_000.0
    link_timeout_s: float = 0.5
    reconnect_min_s: float = 0.2
    reconnect_max_s: float = 5.0
    vent_timeout_s: float = 0.5
    start_enabled: bool = True

    def validate(self) -> None:
        checks = {
            'max_pressure_pa': self.max_pressure_pa > 0,
            'command_timeout_s': self.command_timeout_s > 0,
            'max_rate_pa_per_s': self.max_rate_pa_per_s > 0,
            'link_timeout_s': self.link_timeout_s > 0,
            'reconnect_min_s': self.reconnect_min_s > 0,
            'vent_timeout_s': self.vent_timeout_s > 0,
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f'{name} must be positive')
        if self.reconnect_max_s < self.reconnect_min_s:
            raise ValueError('reconnect_max_s must not be below reconnect_min_s')


class Backoff:
    """Exponential back-off between reconnection attempts."""

    def __init__(self, minimum: float, maximum: float) -> None:
        self.minimum = minimum
        self.maximum = maximum
        self._next = minimum

    def reset(self) -> None:
        self._next = self.minimum

    def delay(self) -> float:
        value = self._next
        self._next = min(self._next * 2.0, self.maximum)
        return value


@dataclass
class DriverDiagnostics:
    """A snapshot for /diagnostics."""

    backend: str
    hardware_id: str
    link_state: str
    enabled: bool
    holding_vented: str | None
    activity: str  # DriverCore.activity()
    firmware: str
    board_max_pa: float
    effective_max_pa: float
    loop_rate_hz: float
    state_age_s: float | None
    pressures_pa: np.ndarray | None
    setpoints_pa: np.ndarray
    targets_pa: np.ndarray
    board_flags: int | None
    last_error: str
    last_rejection: str
    last_ignored: str = ''  # why the last command that was valid was not taken
    counts: dict[str, int] = field(default_factory=dict)


class DriverCore:
    def __init__(
        self,
        backend: Backend,
        config: DriverConfig,
        logger: Logger | None = None,
        command_clock: Callable[[], float | None] | None = None,
        stamp_clock: Callable[[], float | None] | None = None,
    ) -> None:
        config.validate()
        self.backend = backend
        self.config = config
        # seconds the command time-out runs on; None: that clock does not run yet
        self._command_clock = command_clock
        # seconds on the clock of the commands' header stamps (default: the command clock)
        self._stamp_clock = stamp_clock
        self.log: Logger = logger or logging.getLogger('fma_gripper_driver')
        self.link = LinkState.DISCONNECTED
        self.enabled = config.start_enabled
        self.info: BoardInfo | None = None
        self.target = np.zeros(CHAMBER_COUNT)
        self.limiter = RateLimiter(config.max_rate_pa_per_s)
        self.timeout = CommandTimeout(config.command_timeout_s)
        self.backoff = Backoff(config.reconnect_min_s, config.reconnect_max_s)
        self.holding_vented: str | None = 'start-up'
        self.last_error = ''
        self.last_rejection = ''
        self.last_ignored = ''
        self.counts: Counter = Counter()
        self._next_attempt = 0.0
        self._ready_since = 0.0
        self._last_step: float | None = None
        self._loop_rate = 0.0
        self._previous_flags: int | None = None
        self._rejections = LogThrottle()  # per kind of rejection, not per message text
        self._ignored = LogThrottle()
        self._connect_failures = LogThrottle(period=30.0)
        self._faults = LogThrottle()

    # ---- configuration -------------------------------------------------------------------

    @property
    def effective_max_pa(self) -> float:
        board_max = self.info.max_pa if self.info is not None else self.config.max_pressure_pa
        return min(self.config.max_pressure_pa, board_max)

    def reconfigure(self, config: DriverConfig) -> None:
        """Apply new limits at run time (validated first; the current targets re-clamped)."""
        config.validate()
        self.config = config
        self.limiter.max_rate_pa_per_s = config.max_rate_pa_per_s
        self.timeout.timeout_s = config.command_timeout_s
        self.backoff.minimum = config.reconnect_min_s
        self.backoff.maximum = config.reconnect_max_s
        self.target, _ = clamp_setpoints(self.target, self.effective_max_pa)

    # ---- life cycle ----------------------------------------------------------------------

    def start(self, now: float) -> bool:
        """Connect and vent; on failure keep retrying from :meth:`step`."""
        return self._try_connect(now, first=True)

    def shutdown(self) -> bool:
        """Vent (and wait for the board to confirm), then close. Idempotent."""
        if self.link is LinkState.CLOSED:
            return True
        vented = False
        if self.link is LinkState.READY:
            self.counts['vent_shutdown'] += 1
            vented = self.backend.vent(self.config.vent_timeout_s)
            if vented:
                self.log.info('shutdown: board vented')
            else:
                self.log.error('shutdown: the board did not confirm the vent')
                self.backend.emergency_vent()
        self.backend.close()
        self.link = LinkState.CLOSED
        return vented

    def _try_connect(self, now: float, first: bool = False) -> bool:
        self.counts['connect_attempts'] += 1
        try:
            info = self.backend.connect()
        except BackendError as error:
            self._schedule_reconnect(now, str(error))
            return False
        self.info = info
        self._reset_outputs()
        if not self.backend.vent(self.config.vent_timeout_s):
            self.backend.close()
            self._schedule_reconnect(now, 'the board did not confirm the first vent')
            return False
        self.counts['vent_start-up' if first else 'vent_reconnect'] += 1
        self.link = LinkState.READY
        self._ready_since = now
        self._previous_flags = None
        self.backoff.reset()
        self.holding_vented = 'start-up' if first else 'reconnected'
        self.log.info(
            f'{"connected to" if first else "reconnected to"} {self.backend.kind} board at '
            f'{self.backend.hardware_id} (firmware {info.firmware}, max {info.max_pa:.0f} Pa); '
            'vented; accepting commands'
        )
        return True

    def _schedule_reconnect(self, now: float, reason: str, failure: bool = True) -> None:
        self.link = LinkState.DISCONNECTED
        delay = self.backoff.delay()
        self._next_attempt = now + delay
        self.last_error = reason
        if failure:
            self.counts['connect_failures'] += 1
            line = self._connect_failures.line(reason, f'{reason}; retrying in {delay:.1f} s', now)
            if line is not None:
                self.log.error(line)

    def _reset_outputs(self) -> None:
        self.target = np.zeros(CHAMBER_COUNT)
        self.limiter.reset(0.0)
        self.timeout.clear()

    def _link_lost(self, now: float, reason: str) -> None:
        self.counts['link_lost'] += 1
        self.log.error(f'link to the board lost: {reason}; venting and reconnecting')
        self.backend.emergency_vent()
        self.backend.close()
        self._reset_outputs()
        self.holding_vented = 'lost link'
        self.backoff.reset()
        self._schedule_reconnect(now, f'link lost: {reason}', failure=False)

    # ---- inputs --------------------------------------------------------------------------

    def handle_command(self, names: Sequence[str], values: Sequence[float], now: float,
                       stamp_s: float | None = None) -> bool:
        """Take a command if it is valid, fresh and the driver accepts commands; never raises.

        ``stamp_s`` is the command's header stamp in seconds on the stamp clock (None: not
        stamped); a command stamped more than ``command_timeout_s`` before (or after) the
        stamp clock's now is ignored.
        """
        try:
            updated = apply_command(self.target, names, values)
        except CommandError as error:
            self.counts['rejected_commands'] += 1
            self.last_rejection = str(error)
            line = self._rejections.line(error.kind, f'rejected command: {error}', now)
            if line is not None:
                self.log.warning(line)
            return False
        command_now = self._command_now(now)
        if self.link is not LinkState.READY or not self.enabled or command_now is None:
            self.counts['ignored_commands'] += 1
            why = ('link not ready' if self.link is not LinkState.READY
                   else 'disabled (/fma/enable)' if not self.enabled
                   else 'no ROS time yet (use_sim_time: waiting for /clock)')
            self.last_ignored = why
            line = self._ignored.line(why, f'command ignored: {why}; holding vented', now)
            if line is not None:
                self.log.warning(line)
            return False
        stale = self._stale(stamp_s, now)
        if stale is not None:
            kind, why = stale
            self.counts[kind] += 1
            self.last_ignored = why
            line = self._ignored.line(kind, f'command ignored: {why}; the previous command '
                                      'stands and its time-out runs on', now)
            if line is not None:
                self.log.warning(line)
            return False
        if stamp_s is None:
            self.counts['unstamped_commands'] += 1
        clamped, outside = clamp_setpoints(updated, self.effective_max_pa)
        if outside:
            self.counts['clamped_values'] += outside
        self.target = clamped
        self.timeout.feed(command_now)
        self.holding_vented = None
        self.counts['accepted_commands'] += 1
        return True

    def vent(self, reason: str, now: float) -> bool:
        """Vent every chamber now; commands after it are accepted again (unless disabled)."""
        self._reset_outputs()
        self.holding_vented = reason
        self.counts[f'vent_{reason.replace(" ", "_")}'] += 1
        if self.link is not LinkState.READY:
            return False
        confirmed = self.backend.vent(self.config.vent_timeout_s)
        if not confirmed:
            self.log.error(f'vent ({reason}) not confirmed by the board')
        return confirmed

    def set_enabled(self, enabled: bool, now: float) -> bool:
        """Enable accepts commands; disable vents and holds vented. Returns vent success."""
        was_enabled, self.enabled = self.enabled, enabled
        if enabled:
            if not was_enabled and self.holding_vented == 'disabled':
                self.holding_vented = 're-enabled'  # still vented, but no longer disabled
            self.log.info('enabled: accepting commands')
            return True
        self.log.info('disabled: venting and holding vented')
        return self.vent('disabled', now)

    def fault(self, error: BaseException, now: float) -> None:
        """An unexpected exception in the shell or the core: vent, never propagate."""
        self.counts['exceptions'] += 1
        self.last_error = f'{type(error).__name__}: {error}'
        line = self._faults.line(type(error).__name__,
                                 f'unexpected error, venting: {self.last_error}', now)
        if line is not None:
            self.log.error(line)
        try:
            if not self.vent('exception', now):
                self.backend.emergency_vent()
        except Exception as second:
            self.log.error(f'vent after the error failed too: {second}')
            self.backend.emergency_vent()

    # ---- the loop ------------------------------------------------------------------------

    def step(self, now: float) -> None:
        """One control cycle: link health, board alarms, timeout, rate limit, send."""
        dt = 0.0 if self._last_step is None else min(max(now - self._last_step, 0.0), MAX_STEP_S)
        if self._last_step is not None and now > self._last_step:
            rate = 1.0 / (now - self._last_step)
            self._loop_rate = rate if self._loop_rate == 0.0 else 0.9 * self._loop_rate + 0.1 * rate
        self._last_step = now
        if self.link is LinkState.CLOSED:
            return
        if self.link is not LinkState.READY:
            if now >= self._next_attempt:
                self._try_connect(now)
            return
        reason = self.backend.lost_reason()
        if reason is not None:
            self._link_lost(now, reason)
            return
        state = self.backend.read_state()
        if state is None or now - state.received_at > self.config.link_timeout_s:
            if now - self._ready_since > self.config.link_timeout_s:
                self._link_lost(
                    now, f'no state from the board for more than {self.config.link_timeout_s} s'
                )
                return
        else:
            self._check_flags(state, now)
        expired = self._command_timeout(now)
        if expired is not None:
            self.counts['command_timeouts'] += 1
            self.log.warning(f'{expired}: venting until the next one')
            self.vent('command timeout', now)
        output = self.limiter.step(self.target, dt)
        if self.limiter.limiting(self.target):
            self.counts['rate_limited_steps'] += 1
        try:
            self.backend.send_setpoints(output)
        except LinkLostError as error:
            self._link_lost(now, str(error))

    def _command_now(self, now: float) -> float | None:
        return now if self._command_clock is None else self._command_clock()

    def _stale(self, stamp_s: float | None, now: float) -> tuple[str, str] | None:
        """(count name, reason) when a command stamped ``stamp_s`` is too old or too far in
        the future to be taken; None when it is fresh or not stamped."""
        if stamp_s is None:
            return None
        stamp_now = self._command_now(now) if self._stamp_clock is None else self._stamp_clock()
        if stamp_now is None:
            return None  # only with use_sim_time before /clock: refused as such before this
        age = stamp_now - stamp_s
        limit = self.config.command_timeout_s
        if age > limit:
            return 'stale_commands', (f'its stamp is {age:.3f} s old, more than command_timeout '
                                      f'({limit:g} s): delivered late (queued while a link '
                                      'was down?)')
        if age < -limit:
            return 'future_commands', (f'its stamp is {-age:.3f} s in the future, more than '
                                       f'command_timeout ({limit:g} s): the clocks of the '
                                       'camera and of this driver disagree')
        return None

    def _command_timeout(self, now: float) -> str | None:
        """Why the pending command has run out (on the command clock), or None."""
        if self.timeout.last_command is None:
            return None
        command_now = self._command_now(now)
        if command_now is None:
            return 'the ROS clock stopped running (use_sim_time: /clock reads 0)'
        age = self.timeout.age(command_now)
        assert age is not None
        if age < 0.0:
            return f'ROS time jumped back by {-age:.3f} s since the last command'
        if self.timeout.expired(command_now):
            return f'no command for {self.config.command_timeout_s} s'
        return None

    def _check_flags(self, state: BoardState, now: float) -> None:
        previous = self._previous_flags
        self._previous_flags = state.flags
        if previous is None:
            return
        rising = state.flags & ~previous
        if rising & FLAG_WATCHDOG_VENTED:
            self.counts['board_watchdog_trips'] += 1
            self.log.warning('the board vented by its watchdog (link stalled): holding vented')
            self.vent('board watchdog', now)
        if rising & FLAG_OVER_PRESSURE:
            self.counts['board_over_pressure_trips'] += 1
            self.log.error('the board reports over-pressure and vented: holding vented')
            self.vent('board over-pressure', now)
        if rising & FLAG_SUPPLY_LOW:
            self.counts['board_supply_low'] += 1
            self.log.warning('the board reports supply pressure too low for the set-points')

    # ---- outputs -------------------------------------------------------------------------

    def fresh_state(self, now: float) -> BoardState | None:
        """The board's latest reading if the link is up and the reading is recent."""
        if self.link is not LinkState.READY:
            return None
        state = self.backend.read_state()
        if state is None or now - state.received_at > self.config.link_timeout_s:
            return None
        return state

    def activity(self) -> str:
        """What the driver does with commands now, in words (for /diagnostics)."""
        if not self.enabled:
            return 'disabled: holding vented, commands ignored until fma/enable true'
        if self.link is not LinkState.READY:
            return 'vented, commands dropped until the link is back'
        if self.holding_vented:
            return f'vented ({self.holding_vented}), accepting commands: waiting for one'
        return 'accepting commands'

    def diagnostics(self, now: float) -> DriverDiagnostics:
        state = self.backend.read_state() if self.link is LinkState.READY else None
        counts = dict(self.counts)
        counts.update(self.backend.counters.as_dict())
        counts['suppressed_log_lines'] = (
            self._rejections.suppressed + self._ignored.suppressed + self._faults.suppressed
        )
        return DriverDiagnostics(
            backend=self.backend.kind,
            hardware_id=self.backend.hardware_id,
            link_state=self.link.value,
            enabled=self.enabled,
            holding_vented=self.holding_vented,
            activity=self.activity(),
            firmware=self.info.firmware if self.info else '',
            board_max_pa=self.info.max_pa if self.info else float('nan'),
            effective_max_pa=self.effective_max_pa,
            loop_rate_hz=self._loop_rate,
            state_age_s=None if state is None else now - state.received_at,
            pressures_pa=None if state is None else state.pressures_pa.copy(),
            setpoints_pa=self.limiter.output.copy(),
            targets_pa=self.target.copy(),
            board_flags=None if state is None else state.flags,
            last_error=self.last_error,
            last_rejection=self.last_rejection,
            last_ignored=self.last_ignored,
            counts=counts,
        )
