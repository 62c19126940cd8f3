"""bag_record: record topics into a rosbag2 MCAP directory, without ros2cli.

    bag_record TOPIC... -o DIR [--all] [--wait 10] [--max-duration S] [--max-messages N]
               [--compression lz4|zstd|none] [--split-size MB] [--overwrite] [--ros-args ...]
    bag_record --repair DIR

Types come from the graph: each topic is recorded once a publisher of it is seen, with a
QoS that matches its publishers (best effort if one is, transient-local if all are), as raw
CDR (no deserialisation). DIR gets ``metadata.yaml`` version 9 with the offered QoS
profiles and ``DIR_0.mcap`` ... with ``ros2msg`` schemas, as ``ros2 bag record`` writes.
SIGINT or SIGTERM closes the bag cleanly, and more of them while it closes are ignored;
chunks are flushed every ``--flush-interval`` seconds, so even a recorder killed outright
leaves the MCAP files of what came before (readable by bag_play and track_bag), and
``bag_record --repair DIR`` completes such a bag. Exit status: 0 recorded, 2 bad arguments
or nothing to record; with ``--repair``: 0 complete now, 1 writing failed, 2 nothing that
can be repaired there.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

from rclpy.node import Node

from grasp_bags.message_types import UnknownMessageTypeError, message_class
from grasp_bags.qos import describe, subscription_qos
from grasp_bags.rclpy_qos import to_bag_qos, to_rclpy_qos
from grasp_bags.records import BagError
from grasp_bags.repair import RepairError, repair_bag
from grasp_bags.writer import COMPRESSIONS, RECORDING_COMPRESSION, BagWriter
from grasp_runtime import fastest_executor, ros_process, spin_until_stopped
from grasp_runtime.cli_args import non_negative_number, positive_number, split_ros_args
from grasp_runtime.priority import request_realtime

# Recorded by --all only when named: they are about the graph, not the experiment.
ALL_EXCLUDES = ('/rosout', '/parameter_events')


def log(text: str) -> None:
    print(f'bag_record: {text}', file=sys.stderr, flush=True)


class BagRecorder(Node):
    """Subscribes to topics as their publishers appear and writes what arrives to a bag."""

    def __init__(self, options: argparse.Namespace, **kwargs) -> None:
        super().__init__('bag_record', **kwargs)
        self.options = options
        self.wanted = [self.resolve_topic_name(t) for t in options.topics]
        self.writer: BagWriter | None = None
        self.subscribed: dict[str, str] = {}  # topic → type
        self.refused: set[str] = set()
        self.total = 0
        self.started = time.monotonic()
        self.first_message: float | None = None
        self.finished = False
        self.warned_missing = False
        self.discovery = self.create_timer(0.2, self.discover)
        self.flusher = self.create_timer(options.flush_interval, self.flush)
        self.discover()

    def discover(self) -> None:
        """Subscribe to every wanted topic that now has a publisher."""
        names_and_types = dict(self.get_topic_names_and_types())
        if self.options.all:
            candidates = [t for t in names_and_types
                          if t not in ALL_EXCLUDES or t in self.wanted]
        else:
            candidates = [t for t in self.wanted if t in names_and_types]
        for topic in candidates:
            if topic in self.subscribed or topic in self.refused:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            self.subscribe(topic, names_and_types[topic], publishers)
        waited = time.monotonic() - self.started
        if not self.warned_missing and waited >= self.options.wait:
            self.warned_missing = True
            missing = [t for t in self.wanted if t not in self.subscribed]
            if not self.subscribed:
                what = ', '.join(self.wanted) if self.wanted else 'any topic'
                log(f'error: no publisher of {what} appeared within {self.options.wait:g} s; '
                    'nothing recorded')
                self.finished = True
            elif missing:
                log(f'warning: no publisher of {", ".join(missing)} seen within '
                    f'{self.options.wait:g} s; recording them if they appear')

    def subscribe(self, topic: str, types: list[str], publishers) -> None:
        msgtype = types[0]
        if len(types) > 1:
            log(f'warning: {topic} has several types ({", ".join(types)}); recording {msgtype}')
        try:
            cls = message_class(msgtype)
        except UnknownMessageTypeError as error:
            log(f'warning: cannot record {topic}: {error}')
            self.refused.add(topic)
            return
        offered = [to_bag_qos(p.qos_profile) for p in publishers
                   if p.topic_type == msgtype]
        qos = subscription_qos(offered, msgtype)
        if self.writer is None:
            try:
                self.writer = BagWriter(self.options.output, overwrite=self.options.overwrite,
                                        atomic=False, compression=self.options.compression,
                                        chunk_size=self.options.chunk_size,
                                        split_bytes=self.options.split_bytes).open()
            except (BagError, OSError) as error:
                log(f'error: {error}')
                self.finished = True
                return
        self.writer.add_topic(topic, msgtype, offered)
        self.create_subscription(cls, topic, lambda data, t=topic, m=msgtype:
                                 self.on_message(t, m, data), to_rclpy_qos(qos), raw=True)
        self.subscribed[topic] = msgtype
        log(f'recording {topic} ({msgtype}, {describe(qos)})')

    def on_message(self, topic: str, msgtype: str, data: bytes) -> None:
        if self.finished or self.writer is None:
            return
        self.writer.write(topic, msgtype, time.time_ns(), data)
        self.total += 1
        if self.first_message is None:
            self.first_message = time.monotonic()
        if self.options.max_messages and self.total >= self.options.max_messages:
            self.finished = True

    def flush(self) -> None:
        if self.writer is not None:
            self.writer.flush()
        if self.options.max_duration and self.first_message is not None \
                and time.monotonic() - self.first_message >= self.options.max_duration:
            self.finished = True

    def close(self) -> int:
        """Close the bag and print what it holds; the exit status."""
        self.finished = True
        if self.writer is None:
            return 2
        self.writer.close()
        counts = self.writer.counts
        parts = ', '.join(f'{t} {n}' for t, n in counts.items())
        print(f'bag_record: wrote {self.options.output}: {sum(counts.values())} messages '
              f'({parts})', flush=True)
        return 0


def _megabytes(text: str) -> int:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f'{text}: must be zero or positive')
    return int(value * 1024 * 1024)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='bag_record', description=__doc__.split('\n\n')[0])
    p.add_argument('topics', nargs='*', help='topics to record')
    p.add_argument('--output', '-o', type=Path,
                   help='bag directory to write (required, except with --repair)')
    p.add_argument('--repair', type=Path, metavar='DIR',
                   help='instead of recording: complete the bag DIR that a recorder killed '
                        'outright (or a cut-off copy) left without metadata.yaml or without '
                        'the end of its MCAP files; exit 0 when DIR is complete now')
    p.add_argument('--all', '-a', action='store_true',
                   help='record every topic that appears (except /rosout, /parameter_events)')
    p.add_argument('--wait', type=non_negative_number, default=10.0,
                   help='seconds to wait for the topics to appear before warning (default 10)')
    p.add_argument('--max-duration', type=non_negative_number, default=0.0,
                   help='stop this many seconds after the first message (0: until stopped)')
    p.add_argument('--max-messages', type=int, default=0,
                   help='stop after this many messages in all (0: until stopped)')
    p.add_argument('--compression', choices=COMPRESSIONS, default=RECORDING_COMPRESSION,
                   help=f'MCAP chunk compression (default {RECORDING_COMPRESSION}: a third '
                        "less of the recorder's CPU than zstd for a 1.5 times larger bag)")
    p.add_argument('--chunk-size', type=_megabytes, default=1 << 20,
                   help='MCAP chunk size in MB (default 1)')
    p.add_argument('--split-size', dest='split_bytes', type=_megabytes, default=0,
                   help='start a new file when one reaches this many MB (0: never)')
    p.add_argument('--flush-interval', type=positive_number, default=1.0,
                   help='seconds between flushes to disk (default 1)')
    p.add_argument('--overwrite', action='store_true', help='replace an existing DIR')
    p.add_argument('--realtime-priority', type=int, default=0, choices=range(0, 100),
                   metavar='N', help='ask for SCHED_FIFO priority N (1-99), below the loop\'s '
                   '(the demo: 5), so that normal processes cannot starve the recorder while '
                   'the camera waits on it; 0 (default): normal scheduling')
    return p


def repair(path: Path) -> int:
    """``--repair DIR``: 0 complete now (repaired or already), 1 writing failed (the file
    being repaired was not replaced), 2 nothing that can be repaired there (nothing changed)."""
    try:
        result = repair_bag(path, say=log)
    except RepairError as error:
        log(f'error: {error}')
        return 2
    except OSError as error:
        log(f'error: repairing {path} failed; the file being repaired was not replaced: '
            f'{error}')
        return 1
    for note in result.notes:
        log(f'note: {note}')
    if result.changed:
        lost = [f for f in result.files if f.kept_original]
        print(f'bag_record: repaired {path}: {result.messages} messages'
              + (f' (the cut-off originals are kept: {", ".join(f.kept_original for f in lost)}'
                 '; delete them once the bag is checked)' if lost else ''), flush=True)
    else:
        print(f'bag_record: {path} is complete already: nothing to repair', flush=True)
    return 0


def main(args: list[str] | None = None) -> int:
    own, ros_args = split_ros_args(list(args if args is not None else sys.argv))
    options = parser().parse_args(own)
    if options.repair is not None:
        if options.topics or options.all or options.output is not None:
            log('error: --repair DIR takes no topics, --all or --output')
            return 2
        return repair(options.repair)
    if options.output is None:
        log('error: the bag directory to write is missing: -o DIR')
        return 2
    if not options.topics and not options.all:
        log('error: name the topics to record, or give --all')
        return 2
    if options.max_messages < 0:
        log('error: --max-messages must be zero or positive')
        return 2
    if options.output.exists() and not options.overwrite:
        log(f'error: {options.output} exists already (use --overwrite to replace it)')
        return 2
    with ros_process(ros_args) as stop:
        node = BagRecorder(options)
        if options.realtime_priority:
            priority = request_realtime(options.realtime_priority)
            log(priority.message if priority.granted else f'warning: {priority.message}')
        executor, _ = fastest_executor(nodes=[node])  # the Python wait set: 83 % of its CPU
        try:
            executor.add_node(node)
            spin_until_stopped(executor, stop, until=lambda: node.finished)
        finally:
            # A signal here is only recorded: the bag is always closed completely.
            if stop.requested:
                log(f'{stop.signal_name}: closing {options.output}')
            status = node.close()
            if stop.count > 1:
                log(f'ignored {stop.count - 1} more stop signals while stopping')
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
    return status


if __name__ == '__main__':
    sys.exit(main())
