"""bag_play: publish a bag's messages with their original timing, without ros2cli.

    bag_play BAG [--rate 1.0] [--loop] [--topics T ...] [--remap old:=new ...]
             [--start-offset S] [--restamp] [--wait-for-subscribers N] [--delay 1.0]

BAG is anything :class:`grasp_bags.reader.BagReader` reads (rosbag2 directories
of metadata versions 4 to 9 with MCAP or sqlite3 storage, split bags, a bare .mcap or
.db3, ...). Each topic is published with the QoS its publishers offered when it was
recorded (reliable, depth 10, and depth 5 for images, when the bag does not say). Before
the first message it waits ``--delay`` seconds, or until every topic has N subscribers, so
the first messages are not lost to discovery. ``--restamp`` moves header stamps to the time
of the replay, keeping their differences (divided by ``--rate``). A message that does not
decode is skipped with a warning and counted. Exit status: 0 played to the end (or stopped
by SIGINT/SIGTERM), 1 the bag turned out corrupt part-way (what came before was played),
2 bad arguments or an unreadable bag.
"""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from grasp_bags.message_types import UnknownMessageTypeError, message_class
from grasp_bags.playback import PlaybackClock, PlaybackError, parse_remaps
from grasp_bags.qos import describe, publisher_qos
from grasp_bags.rclpy_qos import to_rclpy_qos
from grasp_bags.reader import BagReader
from grasp_bags.records import BagError, normalise_topic
from grasp_common.stamps import set_stamp, stamp_to_ns
from grasp_runtime import stopped_by_signal
from grasp_runtime.cli_args import non_negative_number, positive_number, split_ros_args

MAX_WARNINGS = 5


def log(text: str) -> None:
    print(f'bag_play: {text}', file=sys.stderr, flush=True)


class UsageError(ValueError):
    pass


class _Topic:
    def __init__(self, name: str, msgtype: str, cls: type, publisher) -> None:
        self.name, self.msgtype, self.cls, self.publisher = name, msgtype, cls, publisher


class BagPlayer(Node):
    """Publishes the messages of one bag on the schedule of a :class:`PlaybackClock`."""

    def __init__(self, reader: BagReader, options: argparse.Namespace, **kwargs) -> None:
        super().__init__('bag_play', **kwargs)
        self.reader, self.options = reader, options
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

    def wait_for_subscribers(self) -> None:
        """Give discovery its time: ``--delay``, or until each topic has N subscribers."""
        options = self.options
        if options.wait_for_subscribers <= 0:
            self._sleep_until(time.monotonic_ns() + int(options.delay * 1e9))
            return
        deadline = time.monotonic() + options.wait_timeout
        while rclpy.ok(context=self.context):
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

    def _sleep_until(self, due_ns: int) -> bool:
        """Sleep until ``due_ns`` on the monotonic clock; False when ROS is shutting down."""
        while rclpy.ok(context=self.context):
            remaining = due_ns - time.monotonic_ns()
            if remaining <= 0:
                return True
            time.sleep(min(remaining / 1e9, 0.1))
        return False

    def play_once(self) -> bool:
        """One pass over the bag; False when stopped by a signal."""
        clock = PlaybackClock(self.options.rate, int(self.options.start_offset * 1e9))
        for raw in self.reader.messages(list(self.topics)):
            if not clock.plays(raw.log_time_ns):
                continue
            due = clock.due(raw.log_time_ns, time.monotonic_ns(), time.time_ns())
            if not self._sleep_until(due):
                return False
            try:
                self.publish(self.topics[raw.topic], raw.data, clock)
            except Exception:
                if rclpy.ok(context=self.context):
                    raise
                return False  # a signal shut ROS down while publishing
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
        """Let reliable subscribers acknowledge the last messages before the process ends."""
        for topic in self.topics.values():
            if topic.publisher.qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                topic.publisher.wait_for_all_acked(Duration(seconds=timeout))

    def summary(self, elapsed: float) -> None:
        total = sum(self.published.values())
        parts = ', '.join(f'{t.name} {self.published[name]}' for name, t in self.topics.items())
        print(f'bag_play: published {total} messages in {elapsed:.1f} s ({parts})', flush=True)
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
    rclpy.init(args=ros_args)
    node = None
    status = 0
    started = time.monotonic()
    try:
        node = BagPlayer(reader, options)
        node.wait_for_subscribers()
        started = time.monotonic()
        while rclpy.ok() and node.play_once() and options.loop:
            pass
        if rclpy.ok():
            node.linger()
    except UsageError as error:
        log(f'error: {error}')
        status = 2
    except BagError as error:
        log(f'error: {error}')
        status = 1
    except (KeyboardInterrupt, ExternalShutdownException, RuntimeError) as error:
        if not stopped_by_signal(error):
            raise
    finally:
        if node is not None:
            if status != 2:
                node.summary(time.monotonic() - started)
                for warning in reader.warnings:
                    log(f'warning: the bag ends early: {warning}')
                if reader.warnings and status == 0:
                    status = 1
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
