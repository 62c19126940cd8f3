"""bag_play: publish a bag's messages with their original timing, without ros2cli.

    bag_play BAG [--rate 1.0] [--loop] [--topics T ...] [--remap old:=new ...]
             [--start-offset S] [--restamp] [--clock [HZ]] [--wait-for-subscribers N]
             [--delay 1.0]

BAG is anything :class:`grasp_bags.reader.BagReader` reads (rosbag2 directories
of metadata versions 4 to 9 with MCAP or sqlite3 storage, split bags, a bare .mcap or
.db3, ...). Each topic is published with the QoS its publishers offered when it was
recorded (reliable, depth 10, and depth 5 for images, when the bag does not say). Before
the first message it waits ``--delay`` seconds, or until every topic has N subscribers, so
the first messages are not lost to discovery. ``--restamp`` moves header stamps to the time
of the replay, keeping their differences (divided by ``--rate``). ``--clock [HZ]`` publishes
``/clock`` (default 40 Hz) with the bag's time as the replay reaches it, for a graph with
``use_sim_time``. A message that does not decode is skipped with a warning and counted.
Exit status: 0 played to the end (or stopped by SIGINT/SIGTERM), 1 the bag turned out
corrupt part-way (what came before was played), 2 bad arguments or an unreadable bag.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path
import sys
import time

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock

from grasp_bags.message_types import UnknownMessageTypeError, message_class
from grasp_bags.playback import ClockTicks, PlaybackClock, PlaybackError, parse_remaps
from grasp_bags.qos import describe, publisher_qos
from grasp_bags.rclpy_qos import to_rclpy_qos
from grasp_bags.reader import BagReader
from grasp_bags.records import BagError, normalise_topic
from grasp_common.stamps import set_stamp, stamp_to_ns
from grasp_runtime import StopRequest, ros_process
from grasp_runtime.cli_args import non_negative_number, positive_number, split_ros_args

MAX_WARNINGS = 5
# What ros2 bag play uses for /clock (rclcpp::ClockQoS: sensor data, depth 1), and what
# rclpy's and rclcpp's time sources subscribe with.
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
# Longest sleep between two looks at the stop request.
STOP_POLL_NS = 100_000_000


def log(text: str) -> None:
    print(f'bag_play: {text}', file=sys.stderr, flush=True)


class UsageError(ValueError):
    pass


class _Topic:
    def __init__(self, name: str, msgtype: str, cls: type, publisher) -> None:
        self.name, self.msgtype, self.cls, self.publisher = name, msgtype, cls, publisher


class BagPlayer(Node):
    """Publishes the messages of one bag on the schedule of a :class:`PlaybackClock`."""

    def __init__(self, reader: BagReader, options: argparse.Namespace,
                 stop: StopRequest | None = None, **kwargs) -> None:
        super().__init__('bag_play', **kwargs)
        self.reader, self.options = reader, options
        self.stop = stop if stop is not None else StopRequest()
        self.remaps = parse_remaps(options.remap)
        available = {t.topic: t for t in reader.topics}
        if options.topics:
            wanted = [normalise_topic(t) for t in options.topics]
            unknown = [t for t in wanted if t not in available]
            if unknown:
                known = ', '.join(f'{t.topic} ({t.msgtype})' for t in reader.topics) or 'none'
                raise UsageError(f'{reader.path}: no topic {", ".join(unknown)}; '
                                 f'topics: {known}')
        else:
            wanted = list(available)
        for source in self.remaps:
            if source not in wanted:
                log(f'warning: --remap {source}: the bag plays no such topic')
        self.topics: dict[str, _Topic] = {}
        for name in wanted:
            info = available[name]
            try:
                cls = message_class(info.msgtype)
            except UnknownMessageTypeError as error:
                log(f'warning: not playing {name}: {error}')
                continue
            qos = publisher_qos(info.offered_qos, info.msgtype, options.reliability)
            target = self.remaps.get(name, name)
            publisher = self.create_publisher(cls, target, to_rclpy_qos(qos))
            self.topics[name] = _Topic(target, info.msgtype, cls, publisher)
            arrow = f' → {target}' if target != name else ''
            log(f'{name}{arrow}: {info.count} messages ({info.msgtype}, {describe(qos)})')
        if not self.topics:
            raise UsageError(f'{reader.path}: nothing to play')
        self.published: Counter[str] = Counter()
        self.undecodable: Counter[str] = Counter()
        self.ticks = ClockTicks(options.clock) if options.clock else None
        self.clock_publisher = self.create_publisher(Clock, '/clock', CLOCK_QOS) \
            if self.ticks is not None else None
        self.clock_ticks = 0
        self._pass: PlaybackClock | None = None

    def wait_for_subscribers(self) -> None:
        """Give discovery its time: ``--delay``, or until each topic has N subscribers."""
        options = self.options
        if options.wait_for_subscribers <= 0:
            self._sleep_until(time.monotonic_ns() + int(options.delay * 1e9))
            return
        deadline = time.monotonic() + options.wait_timeout
        while not self.stop.requested:
            short = [t.name for t in self.topics.values()
                     if t.publisher.get_subscription_count() < options.wait_for_subscribers]
            if not short:
                time.sleep(0.2)  # let the other side finish matching its end
                return
            if time.monotonic() > deadline:
                log(f'warning: fewer than {options.wait_for_subscribers} subscribers on '
                    f'{", ".join(short)} after {options.wait_timeout:g} s; playing anyway')
                return
            time.sleep(0.02)

    def _sleep_until(self, due_ns: int, next_log_ns: int | None = None) -> bool:
        """Sleep until ``due_ns`` on the monotonic clock, publishing ``/clock`` on its ticks
        meanwhile (never past ``next_log_ns``, the message not yet published); False when a
        stop signal arrived."""
        while not self.stop.requested:
            now = time.monotonic_ns()
            self._tick(now, next_log_ns)
            remaining = due_ns - now
            if remaining <= 0:
                return True
            if self.ticks is not None and self.ticks.next_ns is not None:
                remaining = min(remaining, max(self.ticks.next_ns - now, 0))
            time.sleep(min(remaining, STOP_POLL_NS) / 1e9)
        return False

    def _tick(self, now_ns: int, limit_ns: int | None) -> None:
        """Publish ``/clock`` if a tick is due: the bag time the replay has reached, held at
        the next message's log time while that one is late, so that no message arrives after
        the clock has passed it."""
        if self.ticks is None or self._pass is None or not self.ticks.due(now_ns):
            return
        reached = self._pass.bag_time(now_ns)
        if reached is None or self.clock_publisher is None:
            return
        message = Clock()
        set_stamp(message.clock, reached if limit_ns is None else min(reached, limit_ns))
        self.clock_publisher.publish(message)
        self.clock_ticks += 1

    def play_once(self) -> bool:
        """One pass over the bag; False when stopped by a signal."""
        clock = PlaybackClock(self.options.rate, int(self.options.start_offset * 1e9))
        self._pass = clock
        for raw in self.reader.messages(list(self.topics)):
            if not clock.plays(raw.log_time_ns):
                continue
            due = clock.due(raw.log_time_ns, time.monotonic_ns(), time.time_ns())
            if self.ticks is not None and self.ticks.next_ns is None:
                self.ticks.start(due)  # the first tick of the pass goes out with its message
            if not self._sleep_until(due, raw.log_time_ns):
                return False
            self.publish(self.topics[raw.topic], raw.data, clock)
        if self.ticks is not None:
            self.ticks.next_ns = None  # the next pass starts its own ticks
        return True

    def publish(self, topic: _Topic, data: bytes, clock: PlaybackClock) -> None:
        try:
            message = deserialize_message(data, topic.cls)
        except Exception as error:  # rclpy raises RMWError (RuntimeError) and others
            self.undecodable[topic.name] += 1
            if sum(self.undecodable.values()) <= MAX_WARNINGS:
                log(f'warning: skipped a message of {topic.name} that does not decode as '
                    f'{topic.msgtype}: {error}')
            return
        header = getattr(message, 'header', None)
        if self.options.restamp and header is not None and hasattr(header, 'stamp'):
            set_stamp(header.stamp, clock.restamp(stamp_to_ns(header.stamp)))
            data = serialize_message(message)
        topic.publisher.publish(data)
        self.published[topic.name] += 1

    def linger(self, timeout: float = 2.0) -> None:
        """Let reliable subscribers acknowledge the last messages before the process ends
        (at most ``timeout`` seconds; a stop signal ends it)."""
        deadline = time.monotonic() + timeout
        for topic in self.topics.values():
            if topic.publisher.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            while not self.stop.requested and time.monotonic() < deadline:
                if topic.publisher.wait_for_all_acked(Duration(seconds=STOP_POLL_NS / 1e9)):
                    break

    def summary(self, elapsed: float) -> None:
        total = sum(self.published.values())
        parts = ', '.join(f'{t.name} {self.published[name]}' for name, t in self.topics.items())
        print(f'bag_play: published {total} messages in {elapsed:.1f} s ({parts})', flush=True)
        if self.ticks is not None:
            print(f'bag_play: published /clock {self.clock_ticks} times', flush=True)
        if self.undecodable:
            parts = ', '.join(f'{n} {c}' for n, c in self.undecodable.items())
            print(f'bag_play: skipped {sum(self.undecodable.values())} messages that did not '
                  f'decode ({parts})', flush=True)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='bag_play', description=__doc__.split('\n\n')[0])
    p.add_argument('bag', type=Path, help='rosbag2 directory, .mcap or .db3 file')
    p.add_argument('--rate', '-r', type=positive_number, default=1.0,
                   help='playback speed factor (default 1.0)')
    p.add_argument('--loop', '-l', action='store_true', help='start again at the end')
    p.add_argument('--topics', nargs='+', help='play only these topics')
    p.add_argument('--remap', '-m', action='append', metavar='OLD:=NEW',
                   help='publish topic OLD as NEW (repeatable)')
    p.add_argument('--start-offset', type=non_negative_number, default=0.0,
                   help='skip this many seconds from the start of the bag')
    p.add_argument('--restamp', action='store_true',
                   help='move header stamps to the replay time (differences kept)')
    p.add_argument('--clock', type=positive_number, nargs='?', const=40.0, default=0.0,
                   metavar='HZ',
                   help="publish /clock with the bag's time at HZ (default 40 when given), "
                        'for nodes with use_sim_time; follows --rate, --loop, --start-offset')
    p.add_argument('--reliability', choices=('recorded', 'reliable', 'best_effort'),
                   default='recorded', help='publisher reliability (default: as recorded)')
    p.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                   help='start once every topic has N subscribers (see --wait-timeout)')
    p.add_argument('--wait-timeout', type=non_negative_number, default=10.0,
                   help='longest wait for subscribers, s (default 10)')
    p.add_argument('--delay', type=non_negative_number, default=1.0,
                   help='seconds to wait before playing, for discovery (default 1)')
    return p


def main(args: list[str] | None = None) -> int:
    own, ros_args = split_ros_args(list(args if args is not None else sys.argv))
    options = parser().parse_args(own)
    try:
        reader = BagReader(options.bag)
        parse_remaps(options.remap)
        PlaybackClock(options.rate, int(options.start_offset * 1e9))
    except (BagError, PlaybackError) as error:
        log(f'error: {error}')
        return 2
    for note in reader.notes:
        log(f'note: {note}')
    if options.clock and options.restamp:
        log('warning: --restamp moves stamps to the system time while --clock serves the '
            "bag's time: nodes with use_sim_time will see the two far apart")
    status = 0
    started = time.monotonic()
    with ros_process(ros_args) as stop:
        node = None
        try:
            node = BagPlayer(reader, options, stop)
            node.wait_for_subscribers()
            started = time.monotonic()
            while node.play_once() and options.loop and not stop.requested:
                if not node.published:
                    log('warning: nothing to play after --start-offset; not looping')
                    break
            node.linger()
        except UsageError as error:
            log(f'error: {error}')
            status = 2
        except BagError as error:
            log(f'error: {error}')
            status = 1
        finally:
            # A signal here is only recorded: the summary and the clean-up always happen.
            if node is not None:
                if status != 2:
                    node.summary(time.monotonic() - started)
                    for warning in reader.warnings:
                        log(f'warning: the bag ends early: {warning}')
                    if reader.warnings and status == 0:
                        status = 1
                node.destroy_node()
    return status


if __name__ == '__main__':
    sys.exit(main())
