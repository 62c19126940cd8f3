"""``fake_valve_board``: a valve board emulator on a pty (serial protocol) or a CAN bus.

    fake_valve_board                       # serial on a new pty; prints its path on stdout
    fake_valve_board --link /tmp/fma-board  # ... and keeps a symlink to it (survives replugs)
    fake_valve_board --can-interface virtual --can-channel test   # CAN instead

The first line on stdout is what a driver connects to (the pty path or the link, or
``can:INTERFACE:CHANNEL``); with a pty and no link, every re-plug prints the new path. Logs go
to stderr. Misbehaviour is chosen by options or, at run time, by lines on stdin:

    drop-acks P | garbage P | corrupt-checksums P     probabilities in [0, 1]
    silent on|off                                      transmit nothing
    disconnect [SECONDS] | reconnect                   unplug (and plug back in after SECONDS)
    stuck CHAMBER|off                                  a valve stuck open (over-pressure test)
    status | quit
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import sys
import threading
import time
from typing import TextIO

from fma_gripper_driver.chambers import CommandError, chamber_index
from fma_gripper_driver.emulator.board_model import DEFAULT_FIRMWARE, BoardConfig, BoardCore
from fma_gripper_driver.emulator.fake_board import (
    CanBoardEmulator,
    Misbehaviour,
    SerialBoardEmulator,
)
from fma_gripper_driver.emulator.runners import CanBoardServer, PtyBoardServer
from fma_gripper_driver.pneumatics import PneumaticConfig
from grasp_common.chambers import CHAMBER_NAMES
from grasp_runtime.stop_request import StopRequest


def _probability(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f'{text} is not a probability in [0, 1]')
    return value


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'{text} is not positive')
    return value


def _non_negative(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f'{text} is negative')
    return value


def _chamber(text: str) -> str:
    if text not in CHAMBER_NAMES:
        raise argparse.ArgumentTypeError(f'{text!r} is not one of {", ".join(CHAMBER_NAMES)}')
    return text


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='fake_valve_board',
        description='Valve board emulator speaking the FMA serial protocol on a pty, or the '
        'CAN protocol on a python-can bus.',
        epilog='Run-time commands on stdin: drop-acks P, garbage P, corrupt-checksums P, '
        'silent on|off, disconnect [S], reconnect, stuck CHAMBER|off, status, quit.',
    )
    link = parser.add_argument_group('link')
    link.add_argument('--link', help='serial: keep a symlink at this path to the current pty')
    link.add_argument('--can-interface', help='use CAN on this python-can interface (virtual, '
                      'socketcan, udp_multicast) instead of a pty')
    link.add_argument('--can-channel', default='fma', help='CAN channel (default: fma)')
    link.add_argument('--can-bitrate', type=int, default=500_000)
    board = parser.add_argument_group('board')
    board.add_argument('--max-pa', type=int, default=250_000,
                       help='set-points above are refused (RANGE) or clamped (CAN)')
    board.add_argument('--over-pressure-pa', type=_positive, default=275_000.0,
                       help='any chamber above this: vent everything')
    board.add_argument('--supply-pressure-pa', type=_positive, default=300_000.0)
    board.add_argument('--time-constant', type=_positive, default=0.15, help='seconds')
    board.add_argument('--vent-rate-pa-per-s', type=_positive, default=1_000_000.0)
    board.add_argument('--watchdog', type=_positive, default=0.5,
                       help='vent after this many seconds without a valid line / heartbeat')
    board.add_argument('--state-rate', type=_positive, default=25.0, help='STA lines per second')
    board.add_argument('--firmware', default=DEFAULT_FIRMWARE)
    bad = parser.add_argument_group('misbehaviour')
    bad.add_argument('--drop-acks', type=_probability, default=0.0,
                     help='probability that a reply (ACK/NAK/INFO) is not sent')
    bad.add_argument('--garbage', type=_probability, default=0.0,
                     help='probability of random bytes before an outgoing line')
    bad.add_argument('--corrupt-checksums', type=_probability, default=0.0,
                     help='probability that an outgoing line has a wrong checksum')
    bad.add_argument('--silent-after', type=_non_negative, help='go silent after S seconds')
    bad.add_argument('--silent-for', type=_positive, help='... for S seconds (default: for good)')
    bad.add_argument('--disconnect-after', type=_non_negative, help='unplug after S seconds')
    bad.add_argument('--disconnect-for', type=_positive, default=1.0,
                     help='... and plug back in after S seconds (default 1)')
    bad.add_argument('--stuck-chamber', type=_chamber, help='this valve is stuck open')
    parser.add_argument('--seed', type=int, help='seed of the misbehaviour dice')
    parser.add_argument('--duration', type=_positive, help='exit after S seconds')
    return parser


def strip_ros_arguments(argv: Sequence[str]) -> list[str]:
    """Drop ``--ros-args ...`` (ros2 run may append it); this is not a ROS node."""
    argv = list(argv)
    if '--ros-args' in argv:
        argv = argv[: argv.index('--ros-args')]
    return argv


class Controller:
    """Applies run-time commands (stdin lines, scheduled events) to a running emulator."""

    def __init__(
        self,
        emulator: SerialBoardEmulator | CanBoardEmulator,
        server: PtyBoardServer | CanBoardServer,
        out: TextIO = sys.stderr,
    ) -> None:
        self.emulator = emulator
        self.server = server
        self.out = out
        self.quit = threading.Event()

    def say(self, text: str) -> None:
        print(f'fake_valve_board: {text}', file=self.out, flush=True)

    def apply(self, line: str) -> None:
        words = line.split()
        if not words:
            return
        command, arguments = words[0].lower(), words[1:]
        behaviour = self.emulator.misbehaviour
        try:
            if command in ('drop-acks', 'garbage', 'corrupt-checksums'):
                value = _probability(arguments[0])
                attribute = {'drop-acks': 'drop_replies', 'garbage': 'garbage',
                             'corrupt-checksums': 'corrupt_checksums'}[command]
                setattr(behaviour, attribute, value)
            elif command == 'silent':
                behaviour.silent = (arguments or ['on'])[0].lower() in ('on', 'true', '1')
            elif command == 'disconnect':
                self.server.disconnect(float(arguments[0]) if arguments else None)
            elif command == 'reconnect':
                self.server.reconnect()
            elif command == 'stuck':
                core = self.emulator.core
                core.stuck_open[:] = False
                if arguments and arguments[0].lower() != 'off':
                    core.stuck_open[chamber_index(arguments[0])] = True
            elif command == 'status':
                self.say(self.status())
                return
            elif command == 'quit':
                self.quit.set()
                return
            else:
                self.say(f'unknown command {line.strip()!r}')
                return
        except (IndexError, ValueError, argparse.ArgumentTypeError, CommandError) as error:
            self.say(f'bad command {line.strip()!r}: {error}')
            return
        self.say(f'ok: {line.strip()}')

    def status(self) -> str:
        core = self.emulator.core
        now = time.monotonic()
        pressures = ' '.join(f'{p:.0f}' for p in core.pressures(now))
        return (
            f'connected={self.server.connected} vented={core.vented} flags=0x{core.flags():02X} '
            f'watchdog_trips={core.watchdog_trips} over_pressure_trips={core.over_pressure_trips} '
            f'pressures=[{pressures}]'
        )

    def read_stdin(self) -> None:
        try:
            for line in sys.stdin:
                self.apply(line)
        except (OSError, ValueError):
            pass


def main(argv: Sequence[str] | None = None) -> int:
    arguments = build_parser().parse_args(
        strip_ros_arguments(sys.argv[1:] if argv is None else argv)
    )
    # SIGINT/SIGTERM end the run (from here on, so also one that comes while the board
    # starts); more of them while it stops are ignored (ros2 launch forwards Ctrl-C, so it
    # comes twice), also while the interpreter exits.
    with StopRequest(keep_after_stop=True) as stop:
        return _run(arguments, stop)


def _run(arguments: argparse.Namespace, stop: StopRequest) -> int:
    config = BoardConfig(
        pneumatics=PneumaticConfig(
            time_constant_s=arguments.time_constant,
            supply_pressure_pa=arguments.supply_pressure_pa,
            vent_rate_pa_per_s=arguments.vent_rate_pa_per_s,
        ),
        max_setpoint_pa=arguments.max_pa,
        over_pressure_pa=arguments.over_pressure_pa,
        watchdog_s=arguments.watchdog,
        firmware=arguments.firmware,
    )
    try:
        config.validate()
    except ValueError as error:
        print(f'fake_valve_board: {error}', file=sys.stderr)
        return 2
    core = BoardCore(config, time.monotonic())
    if arguments.stuck_chamber:
        core.stuck_open[chamber_index(arguments.stuck_chamber)] = True
    misbehaviour = Misbehaviour(
        drop_replies=arguments.drop_acks,
        garbage=arguments.garbage,
        corrupt_checksums=arguments.corrupt_checksums,
    )
    period = 1.0 / arguments.state_rate

    def announce(port: str) -> None:
        print(port, flush=True)

    if arguments.can_interface:
        emulator = CanBoardEmulator(core, misbehaviour, state_period_s=period)
        server = CanBoardServer(
            emulator, arguments.can_interface, arguments.can_channel, arguments.can_bitrate
        )
        try:
            server.start()
        except Exception as error:  # python-can raises many types for a bad bus
            print(f'fake_valve_board: cannot open CAN bus {arguments.can_interface}:'
                  f'{arguments.can_channel}: {error}', file=sys.stderr)
            return 1
        announce(f'can:{arguments.can_interface}:{arguments.can_channel}')
    else:
        emulator = SerialBoardEmulator(core, misbehaviour, state_period_s=period,
                                       seed=arguments.seed)
        first = [True]

        def on_port(port: str) -> None:
            if first[0] or arguments.link is None:
                announce(port)
            first[0] = False

        server = PtyBoardServer(emulator, link_path=arguments.link, on_port=on_port)
        try:
            server.start()
        except OSError as error:
            print(f'fake_valve_board: cannot open a pty: {error}', file=sys.stderr)
            return 1

    controller = Controller(emulator, server)
    threading.Thread(target=controller.read_stdin, name='stdin', daemon=True).start()

    start = time.monotonic()
    schedule: list[tuple[float, str]] = []
    if arguments.silent_after is not None:
        schedule.append((arguments.silent_after, 'silent on'))
        if arguments.silent_for is not None:
            schedule.append((arguments.silent_after + arguments.silent_for, 'silent off'))
    if arguments.disconnect_after is not None:
        schedule.append((arguments.disconnect_after, f'disconnect {arguments.disconnect_for}'))
    schedule.sort()
    try:
        while not stop.requested and not controller.quit.is_set():
            elapsed = time.monotonic() - start
            while schedule and schedule[0][0] <= elapsed:
                controller.apply(schedule.pop(0)[1])
            if arguments.duration is not None and elapsed >= arguments.duration:
                break
            controller.quit.wait(0.02)
    finally:
        server.stop()
        controller.say(f'stopped; {controller.status()}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
