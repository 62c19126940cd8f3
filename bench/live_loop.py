#!/usr/bin/env python3
"""The running graph under load: frames sustained and latency from image stamp to valve command.

Starts the demo's graph of grasp_extract (``grasp_bringup.plan.build_plan``, the installed
executables as ``ros2 run`` would: camera at 640×480 and ``framerate:=RATE``, driver on its
simulated board, and the vision and control nodes, as one process (``--vision one_process``,
``vision_control``) or three (``separate``: snake_tracker, contact_monitor, supervisor)),
optionally with the demo's recorder (``--record``: bag_record of the JPEG stream and the
rest, at the plan's niceness, into a temporary bag) and ``--background-load N`` busy-loop
processes of this bench's own (one core each, bounded in time, started before the graph and
stopped after it). Waits for the first valve command, then listens for DURATION seconds.
``--priority``: the loop's processes at the niceness they ask for (``default``), all at
normal priority (``normal``), or SCHED_FIFO (``fifo``). Every run is each combination of
``--vision``, ``--priority``, ``--background-load``, ``--rates``; every process is stopped at
the end, also on failure.

What is measured, in the listening window (by receipt time here):

- ``camera_hz``: frames the camera made (unique stamps of ``/camera/camera_info``, a small
  reliable message with the image's stamp), and ``images_hz``: ``/camera/image_raw`` frames
  this best-effort subscriber received (with ``--images``: a subscriber of its own, as a
  viewer would be; it costs this process a deserialised frame per message);
- ``command_hz``: ``/fma/command`` messages with a stamp not seen before (the supervisor
  stamps each command with the image that caused it; its keep-alive repeats are left out);
- ``dropped``: camera frames of the window (up to the last command's stamp) that caused no
  command, i.e. frames the loop skipped; and where they and the frames the camera did not
  make went: ``camera_ticks_missed`` (the camera's ticks from its first stamp of the window
  to its last, less the frames it made: a late tick that also made the skipped tick's frame,
  ``frames_caught_up`` in the camera's ``/diagnostics``, missed none), ``camera_caught_up``
  (that counter's growth over the window: frames made late but made),
  ``dropped_before_tracker`` (frames made that the tracker never processed: no
  ``/snakes/bolt`` with their stamp) and
  ``dropped_after_tracker`` (tracked, no command);
- ``latency_ms`` median / p95 / p99: receipt of the command here − its header stamp (the
  image's stamp, set by the camera when it publishes the frame);
- per hop, medians from the image stamp: ``in`` (the frame's arrival in the tracker, its
  ``image_age_ms`` on ``/snakes/status``), ``out`` (``/snakes/bolt`` received here),
  ``contacts`` (``/contacts`` received here) and ``command`` (``/fma/command`` here);
  ``process ms``: the tracker's own time per frame (``process_ms``).

The vision part of the loop is also measured on its own (``--sources replay``): a publisher
of this script's (a child process) sends 640×480 frames of the grasp_extract scenario,
rendered beforehand, at RATE, and ``snake_tracker`` and ``contact_monitor`` process them;
there ``latency_ms`` is from the image stamp to ``/contacts`` (no supervisor: the replayed
world would not answer its commands).

DDS stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) in a domain of its own
(``--domain-id``, default one reserved for the run); the workspace's Fast DDS profile is used when
tools/env.sh set it. Node logs go to bench/out/live_loop/.

    source tools/env.sh && python bench/live_loop.py [--rates 30 60] [--duration 10] \
        [--vision one_process separate] [--background-load 0 1] [--record] [--sources sim] \
        [--priority default normal fifo]

Prints a table; writes bench/out/live_loop.json.
"""

from __future__ import annotations

import argparse
from collections import Counter
import contextlib
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

import numpy as np

from grasp_common.dds import reserve_domain_id
from grasp_common.polygon_wire import header_stamp
from grasp_runtime.background_load import start_busy_loops, stop_busy_loops
from grasp_runtime.node_main import fastest_executor
from grasp_runtime.priority import request_niceness, request_normal, request_realtime

OUT = Path(__file__).resolve().parent / 'out'
OBJECTS = ['finger1', 'finger2', 'bolt']
COLOURS = {  # fma_sim_camera's World.scenario.color_ranges() for grasp_extract
    'finger1': [170, 90, 60, 10, 255, 255],
    'finger2': [102, 90, 60, 122, 255, 255],
    'bolt': [14, 90, 60, 34, 255, 255],
}
#: ``--priority``: ``default``, what the nodes ask for themselves; ``normal``, every node at
#: niceness 0 (parameters, ``-p`` to every node of a process); ``fifo``, the demo's
#: ``realtime`` choice (``grasp_bringup.plan.REALTIME_PRIORITIES``).
PRIORITIES = ('default', 'normal', 'fifo')
#: The listener stands where the driver receives the commands: the driver's priority.
LISTENER_NICENESS = -15
LISTENER_FIFO = 30


def listener_executor(context):
    """rclpy's EventsExecutor where it exists: its dispatch delays a receipt time less."""
    return fastest_executor(context)[0]


def share_dir(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package))


def share(package: str, name: str) -> Path:
    return share_dir(package) / 'config' / name


class Listener:
    """Receipt times (wall clock, ns) and stamps of what the loop publishes."""

    def __init__(self, graph, images: bool = True):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PolygonStamped
        from rclpy.qos import (
            DurabilityPolicy,
            QoSProfile,
            ReliabilityPolicy,
            qos_profile_sensor_data,
        )
        from sensor_msgs.msg import CameraInfo, Image, JointState
        from std_msgs.msg import String

        self.lock = threading.Lock()
        self.events: dict[str, list[tuple[int, int]]] = {
            'camera_info': [], 'image': [], 'snake': [], 'command': [], 'contacts': []}
        self.phases: list[str] = []
        self.tracker_status: dict[str, str] = {}  # the last 'snake_tracker' status values
        # by image stamp: (image age at the tracker ms, its process ms, receipt here ns)
        self.tracker_times: dict[int, tuple[float | None, float | None, int]] = {}
        self.object_levels: list[tuple[int, int, str]] = []  # (receipt, level, message)
        self.camera_counts: list[tuple[int, int]] = []  # (receipt, camera frames_caught_up)
        node = graph.helper
        reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        # Serialized (raw): only the stamp is read, so that this listener takes as little of
        # the machine as it can from the loop it measures.
        node.create_subscription(CameraInfo, '/camera/camera_info',
                                 self._recorder('camera_info'), reliable, raw=True)
        if images:  # costs this process a 640x480 frame per message
            node.create_subscription(Image, '/camera/image_raw', self._recorder('image'),
                                     qos_profile_sensor_data, raw=True)
        node.create_subscription(PolygonStamped, '/snakes/bolt', self._recorder('snake'),
                                 reliable, raw=True)
        node.create_subscription(JointState, '/fma/command', self._recorder('command'),
                                 reliable, raw=True)
        node.create_subscription(JointState, '/contacts', self._recorder('contacts'), reliable,
                                 raw=True)
        node.create_subscription(DiagnosticArray, '/snakes/status', self._on_status, reliable)
        node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, reliable)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(String, '/supervisor/phase',
                                 lambda m: self.phases.append(m.data), latched)

    def _on_status(self, message) -> None:
        received = time.time_ns()
        stamp = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
        with self.lock:
            for status in message.status:
                if status.name == 'snake_tracker':
                    self.tracker_status = {v.key: v.value for v in status.values}
                    self.tracker_times[stamp] = (_float(self.tracker_status.get('image_age_ms')),
                                                 _float(self.tracker_status.get('process_ms')),
                                                 received)
                else:
                    level = status.level if isinstance(status.level, int) else \
                        int.from_bytes(status.level, 'little')
                    self.object_levels.append((received, level, status.message))

    def _on_diagnostics(self, message) -> None:
        received = time.time_ns()
        for status in message.status:
            values = {v.key: v.value for v in status.values}
            if 'frames_caught_up' in values:  # the camera's, once a second
                with self.lock:
                    self.camera_counts.append((received, int(values['frames_caught_up'])))

    def caught_up(self, start_ns: int, end_ns: int) -> int | None:
        """How much the camera's frames_caught_up grew from its last report before
        ``start_ns`` to its last before ``end_ns`` (None: no report on either side)."""
        with self.lock:
            before = [n for r, n in self.camera_counts if r < start_ns]
            until = [n for r, n in self.camera_counts if r < end_ns]
        return until[-1] - before[-1] if before and until else None

    def levels(self, start_ns: int, end_ns: int) -> dict:
        """Object statuses in the window: how many OK, WARN, ERROR, and the commonest not OK."""
        with self.lock:
            inside = [(level, text) for r, level, text in self.object_levels
                      if start_ns <= r < end_ns]
        counts = {name: sum(1 for level, _ in inside if level == value)
                  for name, value in (('ok', 0), ('warn', 1), ('error', 2))}
        reasons = Counter(text.split(':')[0] for level, text in inside if level != 0)
        return {**counts, 'commonest_not_ok': reasons.most_common(1)[0][0] if reasons else None}

    def _recorder(self, kind: str):
        def record(data: bytes) -> None:
            received = time.time_ns()
            sec, nanosec = header_stamp(data)
            stamp = sec * 10**9 + nanosec
            with self.lock:
                self.events[kind].append((received, stamp))
        return record

    def count(self, kind: str) -> int:
        with self.lock:
            return len(self.events[kind])

    def window(self, kind: str, start_ns: int, end_ns: int) -> list[tuple[int, int]]:
        with self.lock:
            return [(r, s) for r, s in self.events[kind] if start_ns <= r < end_ns]


def first_receipts(events: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The first receipt of each stamp (a repeated stamp is a keep-alive, not a new cause)."""
    seen, out = set(), []
    for received, stamp in sorted(events):
        if stamp not in seen:
            seen.add(stamp)
            out.append((received, stamp))
    return out


def graph_plan(vision: str, bag_dir: Path, priority: str = 'default'):
    """The demo's plan of grasp_extract, the vision and control nodes as ``vision`` says,
    real-time with ``priority`` fifo (the demo's ``realtime``)."""
    from grasp_bringup.graph_options import parse_options
    from grasp_bringup.plan import build_plan

    return build_plan('grasp_extract', 0, share_dir, bag_dir, parse_options(
        {'vision': vision, 'realtime': str(priority == 'fifo')}))


def start_graph(plan, rate: float, record: bool, log_dir: Path, env: dict,
                priority: str = 'default') -> list:
    """Every process of ``plan`` (the recorder only with ``record``), the camera at ``rate``
    and 640×480, at the ``priority`` of :data:`PRIORITIES`; returns the started children
    (grasp_runtime's ChildProcess)."""
    import dataclasses

    from grasp_runtime.processes import ChildProcess, installed_executable

    children = []
    for spec in plan.nodes:
        if spec.name == 'bag_record' and not record:
            continue
        if spec.name == 'camera':
            spec = dataclasses.replace(spec, parameters={
                **spec.parameters, 'framerate': float(rate), 'image_width': 640,
                'image_height': 480})
        if priority == 'normal' and spec.name != 'bag_record':
            spec = dataclasses.replace(spec, parameters={
                **spec.parameters, 'niceness': 0, 'realtime_priority': 0})
        command = spec.command(installed_executable(spec.package, spec.executable))
        children.append(ChildProcess(spec.name, command, log_dir / f'{spec.name}.log', env,
                                     die_with_parent=False))
    return children


REPLAY_FRAMES = 90  # rendered once; played forwards and backwards (no jump in the scene)


def replay_frames(count: int):
    """grasp_extract at 640×480 as the replay sends it: the fingers close on the bolt and lift
    it (as bags/make_sample_bags.py drives the world); the world and its ``count`` images."""
    from fma_sim_camera.world import World

    world = World.from_scenario('grasp_extract', seed=0, image_size=(640, 480))
    images = []
    for index in range(count):
        t = index / 15.0
        pressure = 50e3 * min(1.0, max(0.0, (t - 0.2) / 2.0))
        frame = world.step(1.0 / 15.0, {'finger1_a': pressure, 'finger2_a': pressure},
                           0.02 if t >= 2.6 else 0.0)
        images.append(frame.image)
    return world, images


def publish_replay(rate: float, seconds: float) -> None:
    """Child process: grasp_extract frames rendered headless, sent at ``rate`` for ``seconds``.

    The fingers close on the bolt and lift it (as bags/make_sample_bags.py drives the world),
    each frame stamped with this clock when it is sent, with its CameraInfo, on the camera
    node's QoS.
    """
    import rclpy
    from std_msgs.msg import Header

    from fma_sim_camera.messages import camera_info_message, image_message
    from grasp_runtime.qos import IMAGES as IMAGE_QOS

    world, images = replay_frames(REPLAY_FRAMES)
    messages = []
    for image in images:
        header = Header(frame_id='camera_optical_frame')
        messages.append((image_message(image, header),
                         camera_info_message(world.camera_matrix(), 640, 480, header)))
    order = list(range(REPLAY_FRAMES)) + list(range(REPLAY_FRAMES - 2, 0, -1))
    rclpy.init()
    node = rclpy.create_node('bench_replay_camera')
    images = node.create_publisher(type(messages[0][0]), '/camera/image_raw', IMAGE_QOS)
    infos = node.create_publisher(type(messages[0][1]), '/camera/camera_info', 10)
    print('replay: ready', flush=True)
    period = 1.0 / rate
    start = time.monotonic()
    index = 0
    try:
        while time.monotonic() - start < seconds:
            while time.monotonic() < start + index * period:
                time.sleep(0.0005)
            image, info = messages[order[index % len(order)]]
            stamp = node.get_clock().now().to_msg()
            image.header.stamp = stamp
            info.header.stamp = stamp
            images.publish(image)
            infos.publish(info)
            index += 1
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def start_vision(procs) -> None:
    procs.start('grasp_vision_snakes', 'snake_tracker',
                params_files=[share('grasp_vision_snakes', 'snake_tracker.yaml')],
                parameters={'objects': OBJECTS, 'publish_debug_image': False,
                            **{f'{o}.color_range': COLOURS[o] for o in OBJECTS}})
    procs.start('grasp_vision_snakes', 'contact_monitor', parameters={'objects': OBJECTS})


def stop_child(child: subprocess.Popen) -> None:
    """SIGINT, then SIGTERM, then SIGKILL to the child's process group."""
    for sig, timeout in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 5.0)):
        if child.poll() is not None:
            return
        try:
            os.killpg(child.pid, sig)
        except ProcessLookupError:
            return
        try:
            child.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            continue


def measure_rate(source: str, rate: float, duration: float, domain_id: int, env: dict,
                 log_dir: Path, startup_timeout: float, images: bool = False,
                 vision: str = 'one_process', load: int = 0, record: bool = False,
                 priority: str = 'default') -> dict:
    """One run: start the graph (``sim``: the whole loop; ``replay``: vision only), listen."""
    import tempfile

    from grasp_testing.graph import RosTestGraph
    from grasp_testing.processes import NodeProcesses

    log_dir.mkdir(parents=True, exist_ok=True)
    procs = NodeProcesses(log_dir, env=env)
    graph = RosTestGraph(domain_id=domain_id, executor=listener_executor)
    # The listener stands where the driver receives the commands: at the driver's priority
    # when the loop asks for its own, at normal priority when it does not.
    request_normal()
    if priority != 'normal':
        listener = request_realtime(LISTENER_FIFO) if priority == 'fifo' else \
            request_niceness(LISTENER_NICENESS)
        if not listener.granted:
            print(f'listener: {listener.message}', flush=True)
    child = None
    children: list = []
    output = 'command' if source == 'sim' else 'contacts'
    bags = tempfile.TemporaryDirectory(prefix='live_loop_bag_')
    cpu: dict[str, float] = {}
    busy = start_busy_loops(load, startup_timeout + duration + 20.0, log_dir)
    try:
        listener = Listener(graph, images)
        if source == 'sim':
            children = start_graph(graph_plan(vision, Path(bags.name) / 'bag', priority),
                                   rate, record, log_dir, env, priority)
        else:
            start_vision(procs)
            with open(log_dir / 'replay.log', 'wb') as log:
                child = subprocess.Popen(
                    [sys.executable, __file__, '--publish-replay', str(rate),
                     str(startup_timeout + duration + 5.0)],
                    env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                    start_new_session=True)
        everything = [*procs.started, *children]
        deadline = time.monotonic() + startup_timeout
        while listener.count(output) == 0:
            dead = [p.name if hasattr(p, 'name') else Path(p.command[0]).name
                    for p in everything if not p.running()]
            if child is not None and child.poll() is not None:
                dead.append('replay publisher')
            if dead:
                raise RuntimeError(f'{", ".join(dead)} exited before the first {output}; '
                                   f'logs in {log_dir}')
            if time.monotonic() > deadline:
                raise RuntimeError(f'no {output} within {startup_timeout:g} s of start '
                                   f'(camera_info {listener.count("camera_info")}, snakes '
                                   f'{listener.count("snake")}); logs in {log_dir}')
            time.sleep(0.05)
        time.sleep(1.0)  # let the first frames' start-up pass
        cpu_before = {c.name: c.cpu_seconds() for c in children}
        listener_before = time.process_time()  # this process: the listener's threads
        start = time.time_ns()
        time.sleep(duration)
        end = time.time_ns()
        cpu = {c.name: round(100 * ((c.cpu_seconds() or 0.0) - (cpu_before[c.name] or 0.0))
                             / ((end - start) / 1e9), 1) for c in children}
        cpu['listener (this bench)'] = round(
            100 * (time.process_time() - listener_before) / ((end - start) / 1e9), 1)
        time.sleep(0.5)  # what is still in flight for the window's last frames
        crashed = [getattr(p, 'name', None) or Path(p.command[0]).name
                   for p in everything if not p.running()]
        return {'source': source, 'vision': vision if source == 'sim' else 'separate',
                'background_load': load, 'record': record and source == 'sim',
                'priority': priority, 'cpu_percent': cpu,
                **summarise(listener, output, rate, start, end, crashed)}
    finally:
        if child is not None:
            stop_child(child)
        for started in reversed(children):
            started.stop()
        procs.stop_all()
        stop_busy_loops(busy)
        graph.close()
        bags.cleanup()


def summarise(listener: Listener, output: str, rate: float, start: int, end: int,
              crashed: list[str]) -> dict:
    """Rates in the window [start, end) and the latency from image stamp to ``output``."""
    seconds = (end - start) / 1e9
    images = listener.window('image', start, end)
    snakes = first_receipts(listener.window('snake', start, end))
    # The frames the camera made: every stamp seen on camera_info, and also on the images and
    # snakes (this listener can miss camera_info messages: in one run of replayed frames at
    # 30 Hz it counted 24 Hz of them where the tracker processed 30).
    frames = first_receipts(listener.window('camera_info', start, end)
                            + [(r, s) for r, s in snakes]
                            + [(r, s) for r, s in first_receipts(images)])
    # Outputs may arrive a little after the window for frames made inside it.
    outputs = first_receipts(listener.window(output, start, end + 500_000_000))
    frame_stamps = {s for _, s in frames}
    outputs = [(r, s) for r, s in outputs if s in frame_stamps]
    last = max((s for _, s in outputs), default=0)
    considered = [s for s in frame_stamps if s <= last]
    produced = {s for _, s in outputs}
    latency = np.array([(r - s) / 1e6 for r, s in outputs]) if outputs else np.array([np.nan])
    tracker_latency = np.array([(r - s) / 1e6 for r, s in snakes]) if snakes else \
        np.array([np.nan])
    contacts = first_receipts(listener.window('contacts', start, end + 500_000_000))
    with listener.lock:
        times = {stamp: listener.tracker_times[stamp] for stamp in frame_stamps
                 if stamp in listener.tracker_times}
    hops = {
        'in': [age for age, _, _ in times.values() if age is not None],
        'out': list(tracker_latency),
        'contacts': [(r - s) / 1e6 for r, s in contacts if s in frame_stamps],
        'command': list(latency),
    }
    # Where frames were lost: ticks the camera missed (the ticks its stamps span, less the
    # frames it made: a tick late by a period makes two frames in a row, which a count of
    # gaps between stamps took for a missed one), frames it made that the tracker never
    # processed (no /snakes message) and frames processed without an output.
    ordered = sorted(frame_stamps)
    ticks = round((ordered[-1] - ordered[0]) * rate / 1e9) + 1 if ordered else 0
    tracked = {s for _, s in snakes}
    return {
        'rate_hz': rate,
        'output': output,
        'camera_ticks_missed': max(ticks - len(ordered), 0),
        'camera_caught_up': listener.caught_up(start, end),
        'dropped_before_tracker': len([s for s in considered if s not in tracked]),
        'dropped_after_tracker': len([s for s in considered
                                      if s in tracked and s not in produced]),
        'window_s': round(seconds, 2),
        'camera_hz': round(len(frames) / seconds, 1),
        'images_hz': round(len(images) / seconds, 1),
        'tracker_hz': round(len(snakes) / seconds, 1),
        'output_hz': round(len(produced) / seconds, 1),
        'frames': len(frames),
        'frames_with_output': len(produced),
        'dropped': len([s for s in considered if s not in produced]),
        'dropped_fraction': round(1 - len(produced) / len(considered), 4) if considered else None,
        'latency_ms_median': round(float(np.median(latency)), 2),
        'latency_ms_p95': round(float(np.percentile(latency, 95)), 2),
        'latency_ms_p99': round(float(np.percentile(latency, 99)), 2),
        'hop_ms_median': {name: _median(values) for name, values in hops.items()},
        'hop_ms_p95': {name: _percentile(values, 95) for name, values in hops.items()},
        'tracker_process_ms_frame_median': _median(
            [ms for _, ms, _ in times.values() if ms is not None]),
        'tracker_process_ms_frame_p95': _percentile(
            [ms for _, ms, _ in times.values() if ms is not None], 95),
        'tracker_latency_ms_median': round(float(np.median(tracker_latency)), 2),
        'tracker_process_ms_median': _float(listener.tracker_status.get('process_ms_median')),
        'object_statuses': listener.levels(start, end),
        'phases': list(listener.phases),
        'exited_early': crashed,
    }


def _median(values: list[float]) -> float | None:
    return _percentile(values, 50)


def _percentile(values: list[float], q: float) -> float | None:
    finite = [v for v in values if np.isfinite(v)]
    return round(float(np.percentile(finite, q)), 2) if finite else None


def _float(text: str | None) -> float | None:
    try:
        return float(text) if text is not None else None
    except ValueError:
        return None


def sustained(rows: list[dict]) -> float | None:
    """The output rate of the fastest run that kept (almost) every frame the camera made."""
    kept = [r for r in rows if r['dropped_fraction'] is not None
            and r['dropped_fraction'] <= 0.02]
    return max((r['output_hz'] for r in kept), default=None)


def camera_limited(rows: list[dict]) -> list[float]:
    """The rates at which the frame source itself stayed below 95 % of what it was asked."""
    return [r['rate_hz'] for r in rows if r['camera_hz'] < 0.95 * r['rate_hz']]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[30.0, 60.0])
    parser.add_argument('--duration', type=float, default=10.0, help='seconds per rate')
    parser.add_argument('--sources', nargs='+', choices=['sim', 'replay'],
                        default=['sim', 'replay'])
    parser.add_argument('--vision', nargs='+', choices=['one_process', 'separate'],
                        default=['one_process', 'separate'],
                        help='the graphs to measure (sim): vision_control, or three processes')
    parser.add_argument('--background-load', type=int, nargs='+', default=[0], metavar='N',
                        help='busy-loop processes of the bench beside the graph, one core '
                        'each; several values: a run for each')
    parser.add_argument('--record', action='store_true',
                        help="run the demo's recorder too (bag_record of the JPEG stream and "
                        'the rest, at the plan\'s niceness, into a temporary bag)')
    parser.add_argument('--priority', nargs='+', choices=PRIORITIES, default=['default'],
                        help="default: the loop's processes at the niceness they ask for "
                        '(camera -5, vision -10, driver -15); normal: all at 0; fifo: '
                        'SCHED_FIFO camera 15, vision 20, driver 30, recorder 5. Several: a '
                        'run of each')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='default: one reserved for this run (grasp_common.dds)')
    parser.add_argument('--startup-timeout', type=float, default=60.0)
    parser.add_argument('--images', action='store_true',
                        help='also subscribe to /camera/image_raw here (frames are counted by '
                        '/camera/camera_info anyway); on 2 cores a Python subscriber of '
                        '640x480 frames at 60 Hz takes CPU from the graph')
    parser.add_argument('--no-images', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--publish-replay', nargs=2, type=float, metavar=('RATE', 'SECONDS'),
                        help=argparse.SUPPRESS)
    parser.add_argument('--output', type=Path, default=OUT / 'live_loop.json')
    args = parser.parse_args()
    if args.publish_replay:
        publish_replay(*args.publish_replay)
        return
    if any(n < 0 for n in args.background_load):
        parser.error('--background-load: a number of processes, 0 or more')
    reservation = contextlib.ExitStack()  # held until the process exits
    if args.domain_id is None:
        args.domain_id = reservation.enter_context(reserve_domain_id())
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
           'ROS_DOMAIN_ID': str(args.domain_id)}
    os.environ.update({k: env[k] for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID')})
    load_before = os.getloadavg()[0]
    rows = []
    for source in args.sources:
        for vision in (args.vision if source == 'sim' else ['separate']):
            for priority in (args.priority if source == 'sim' else ['default']):
                for load in args.background_load:
                    for rate in args.rates:
                        name = f'{source}_{vision}_{priority}_load{load}_{rate:g}hz'
                        rows.append(measure_rate(
                            source, rate, args.duration, args.domain_id, env,
                            OUT / 'live_loop' / name, args.startup_timeout, args.images,
                            vision, load, args.record, priority))
                        print(f'{name} measured (load average {os.getloadavg()[0]:.1f})',
                              flush=True)
    print(f'640x480 grasp_extract, {args.duration:g} s per run, domain {args.domain_id}, '
          f'{os.cpu_count()} CPUs, load average {load_before:.1f} before, '
          f'{os.getloadavg()[0]:.1f} after; recorder {"on" if args.record else "off"}; sim: '
          'camera -> vision and control -> /fma/command; replay: pre-rendered frames -> '
          'tracker -> /contacts. Hops: median ms from the image stamp')
    print(f'{"source":<7} {"vision":<11} {"priority":>8} {"load":>4} {"rate":>4} {"camera Hz":>9} '
          f'{"out Hz":>6} {"dropped":>9} {"median":>6} {"p95":>6} {"p99":>6} | {"in":>5} '
          f'{"out":>5} {"cont.":>5} {"cmd":>5} | {"process":>7}')
    for r in rows:
        hop = r['hop_ms_median']
        cells = ' '.join(f'{hop[k]:>5.1f}' if hop[k] is not None else f'{"-":>5}'
                         for k in ('in', 'out', 'contacts', 'command'))
        process = r['tracker_process_ms_frame_median'] or r['tracker_process_ms_median']
        print(f'{r["source"]:<7} {r["vision"]:<11} {r["priority"]:>8} '
              f'{r["background_load"]:>4} '
              f'{r["rate_hz"]:>4g} {r["camera_hz"]:>9.1f} {r["output_hz"]:>6.1f} '
              f'{r["dropped"]:>4}/{r["frames"]:<4} {r["latency_ms_median"]:>6.1f} '
              f'{r["latency_ms_p95"]:>6.1f} {r["latency_ms_p99"]:>6.1f} | {cells} | '
              f'{process or float("nan"):>7.1f}')
        p95 = r.get('hop_ms_p95') or {}
        if p95:
            print('        p95: ' + ', '.join(f'{k} {v:.1f}' for k, v in p95.items()
                                           if v is not None)
                  + (f', process {r["tracker_process_ms_frame_p95"]:.1f}'
                     if r.get('tracker_process_ms_frame_p95') is not None else ''))
        if r['dropped'] or r.get('camera_ticks_missed'):
            caught_up = r.get('camera_caught_up')
            late = f' ({caught_up} made late, after a late tick)' if caught_up else ''
            print(f'        lost: {r["camera_ticks_missed"]} camera ticks missed{late}; of the '
                  f'frames made, {r["dropped_before_tracker"]} never tracked, '
                  f'{r["dropped_after_tracker"]} tracked without {r["output"]}')
        if r.get('cpu_percent'):
            print('        CPU % of a core: ' + ', '.join(
                f'{name} {value:g}' for name, value in r['cpu_percent'].items()))
        if r['exited_early']:
            print(f'        exited before the end: {", ".join(r["exited_early"])}')
    loop = [r for r in rows if r['source'] == 'sim' and r['background_load'] == 0
            and r['vision'] == args.vision[0]]
    vision = [r for r in rows if r['source'] == 'replay']
    summary = {
        'loop_hz_sustained': sustained(loop),
        'loop_hz_sustained_note': 'the /fma/command rate of the fastest sim run in which at '
        'most 2% of the frames the camera made caused no command; null: no run did (or the '
        'sim source was not run). See loop_camera_limited_at: where the simulated camera '
        'itself made fewer than 95% of the frames asked for, that rate is the camera\'s limit',
        'loop_camera_limited_at': camera_limited(loop),
        'vision_hz_sustained_replay': sustained(vision),
        'vision_replay_source_limited_at': camera_limited(vision),
    }
    if loop:
        fastest = max(loop, key=lambda r: r['rate_hz'])
        summary.update({'latency_ms_median': fastest['latency_ms_median'],
                        'latency_ms_p95': fastest['latency_ms_p95'],
                        'latency_rate_hz': fastest['rate_hz']})
    for r in rows:
        prefix = 'loop' if r['source'] == 'sim' else 'vision_replay'
        if r['source'] == 'sim':
            prefix += f'_{r["vision"]}_{r["priority"]}_load{r["background_load"]}'
        summary[f'{prefix}_hz_at_{r["rate_hz"]:g}'] = r['output_hz']
        summary[f'{prefix}_camera_hz_at_{r["rate_hz"]:g}'] = r['camera_hz']
        summary[f'{prefix}_latency_ms_median_at_{r["rate_hz"]:g}'] = r['latency_ms_median']
        summary[f'{prefix}_latency_ms_p95_at_{r["rate_hz"]:g}'] = r['latency_ms_p95']
    print(f'loop_hz_sustained: {summary["loop_hz_sustained"]}'
          + (f' (the camera made fewer frames than asked at '
             f'{", ".join(f"{r:g}" for r in summary["loop_camera_limited_at"])} Hz)'
             if summary['loop_camera_limited_at'] else '')
          + f'; vision_hz_sustained_replay: {summary["vision_hz_sustained_replay"]}; '
          f'latency_ms_median: {summary.get("latency_ms_median")}')
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({'summary': summary, 'rows': rows}, indent=2))
    print(f'wrote {args.output}')


if __name__ == '__main__':
    main()
