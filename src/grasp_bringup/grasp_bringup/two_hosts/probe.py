"""The robot side of the two-host test bed: what it measures there, and the link it pulls.

    python -m grasp_bringup.two_hosts.probe --result RESULT.json --interface IF
        --objects finger1,finger2,bolt [--compressed] [--timeout 120]
        [--cut-phase grasp --cut-after 1.0 --cut-for 3.0 --settle 5.0 --command-timeout 1.0]

A ROS process that :mod:`grasp_bringup.two_hosts.bed` starts inside the robot's namespace,
next to the camera and the driver, so that everything it measures is measured where the
valves are, on the robot's clock:

* the supervisor's phases (the demo's :class:`~grasp_bringup.supervisor_watch.
  SupervisorWatch`, whose latency probe takes the middleware's receipt time of every
  ``/fma/command``: image stamp to valve command, both on this host's clock);
* the camera's frames (stamps of ``/sim/ground_truth/<first object>``, published with every
  frame), the frames the tracker processed on the workstation (stamps of ``/snakes/status``,
  which come back over the link), the JPEG size of each frame with ``--compressed``;
* the measured pressures (``/fma/state``) and the driver's ``/diagnostics``;
* the byte counters of the robot's end of the link.

It prints ``PROBE ready`` once the tracker's status and the driver's state arrive (the bed
starts the supervisor then), waits for the run to start and end, and writes RESULT.json: the
frame rate, dropped frames and latency as the demo's report computes them
(:mod:`grasp_bringup.reporting.figures`), the bytes each way over the link and the image bytes.

With ``--cut-phase``: ``--cut-after`` seconds into that phase it takes the robot's end of the
link down (``ip link set IF down``, in its own namespace), measures how long the measured
pressures take to reach zero, brings the link back after ``--cut-for`` seconds, watches
``--settle`` seconds that nothing inflates again while the commands queued during the cut
arrive (the driver counts them as ``stale_commands``), then asks the supervisor to start
again (``/supervisor/start``; the tracker re-initialised first with ``/snakes/reinitialize``
if a snake was lost) and measures that run to its end.

Exit status 0 when it got to the end (whatever the supervisor's outcome: RESULT.json says),
1 on its time-out, 130 when stopped by a signal; RESULT.json is written in every case.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import json
import math
from pathlib import Path
import subprocess
import sys
import time
from typing import Any

COUNTERS = ('tx_bytes', 'rx_bytes', 'tx_packets', 'rx_packets')
ZERO_PA = 1.0  # "zero": below 1 Pa (the board reports whole pascals)
TERMINAL = ('done', 'failed', 'aborted')


def read_counters(interface: str) -> dict[str, int]:
    """The link's byte and packet counters as this namespace sees them."""
    root = Path('/sys/class/net') / interface / 'statistics'
    return {name: int((root / name).read_text()) for name in COUNTERS}


def pressure_stats(samples: list[tuple[float, float]], since: float,
                   until: float = math.inf) -> dict[str, Any]:
    """Of ``(time, largest chamber pressure)`` samples in [since, until): the largest, and
    the first time from which every later sample in the span is zero."""
    span = [(t, p) for t, p in samples if since <= t < until]
    if not span:
        return {'samples': 0, 'max_pa': None, 'zero_from': None}
    zero_from = None
    for t, p in reversed(span):
        if p >= ZERO_PA:
            break
        zero_from = t
    return {'samples': len(span), 'max_pa': max(p for _, p in span), 'zero_from': zero_from}


def window_figures(frames: dict[int, int], processed: set[int],
                   commands: dict[int, int], since_ns: int, until_ns: int,
                   contacts: dict[int, int] | None = None) -> dict[str, Any]:
    """Frame rate, dropped frames and latency of the frames stamped in [since, until], as
    the demo's report computes them from a recorded run (:mod:`reporting.figures`); with
    ``contacts`` (receipts of ``/contacts``) also the latency to them, the loop's part before
    the supervisor."""
    import numpy as np

    from grasp_bringup.reporting.bag_data import RunData
    from grasp_bringup.reporting.figures import frame_rate, latency_samples

    def inside(stamp: int) -> bool:
        return since_ns <= stamp <= until_ns

    data = RunData(path=Path('.'),
                   image_stamps={s: r for s, r in frames.items() if inside(s)},
                   tracker_levels={s: {} for s in processed if inside(s)},
                   probe={'/fma/command': sorted((s, r) for s, r in commands.items()
                                                 if inside(s)),
                          '/contacts': sorted((s, r) for s, r in (contacts or {}).items()
                                              if inside(s))})
    rate = frame_rate(data)
    stages = latency_samples(data)

    def stats(values: list[float]) -> dict[str, Any]:
        samples = np.array(values, dtype=float)
        if not samples.size:
            return {'median': None, 'p95': None, 'samples': 0}
        return {'median': round(float(np.median(samples)), 2),
                'p95': round(float(np.percentile(samples, 95)), 2), 'samples': int(samples.size)}

    return {'fps': rate['fps'], 'camera_fps': rate['camera_fps'],
            'camera_frames': rate['camera_frames'], 'frames_processed': rate['frames_processed'],
            'dropped_frames': rate['dropped_frames'], 'latency_ms': stats(stages['command']),
            'contacts_latency_ms': stats(stages['contacts_probe']),
            'latency_samples_ms': [round(float(v), 1) for v in stages['command']]}


def _make_probe(objects: list[str], compressed: bool, **kwargs: Any) -> Any:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PolygonStamped
    from sensor_msgs.msg import CameraInfo, CompressedImage, JointState
    from std_srvs.srv import Trigger

    from grasp_bringup.supervisor_watch import SupervisorWatch
    from grasp_common.stamps import stamp_to_ns
    from grasp_runtime import qos

    class RobotProbe(SupervisorWatch):
        def __init__(self) -> None:
            super().__init__(**kwargs)
            self.phase_wall_ns: list[tuple[str, int]] = []  # each phase change, system time
            self.pressures: list[tuple[float, float]] = []  # (monotonic s, largest Pa)
            self.frames: dict[int, int] = {}  # camera frame stamp → receipt (system ns)
            self.processed: set[int] = set()  # stamps of the frames the tracker processed
            self.tracker: dict[str, str] = {}
            self.driver: dict[str, str] = {}
            self.jpeg_bytes: dict[int, int] = {}
            self.frame_bytes: int | None = None  # of one raw frame, from the camera info
            self.create_subscription(JointState, '/fma/state', self._on_state, qos.DEFAULT)
            self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                     qos.DEFAULT)
            self.create_subscription(PolygonStamped, f'/sim/ground_truth/{objects[0]}',
                                     self._on_truth, qos.DEFAULT)
            self.create_subscription(DiagnosticArray, '/snakes/status', self._on_tracker,
                                     qos.DEFAULT)
            self.create_subscription(CameraInfo, '/camera/camera_info', self._on_info,
                                     qos.DEFAULT)
            if compressed:
                self.create_subscription(CompressedImage, '/camera/image_raw/compressed',
                                         self._on_jpeg, qos.SENSOR_DATA)
            self.start_client = self.create_client(Trigger, '/supervisor/start')
            self.reinitialize_client = self.create_client(Trigger, '/snakes/reinitialize')
            self.trigger = Trigger

        def _on_phase(self, message: Any) -> None:
            before = len(self.changes)
            super()._on_phase(message)
            if len(self.changes) > before:
                self.phase_wall_ns.append((message.data, time.time_ns()))

        def _on_state(self, message: Any) -> None:
            self.pressures.append((time.monotonic(), max(message.effort, default=0.0)))

        def _on_diagnostics(self, message: Any) -> None:
            for status in message.status:
                if status.name.endswith('valve board'):
                    self.driver = {v.key: v.value for v in status.values}

        def _on_truth(self, message: Any) -> None:
            self.frames.setdefault(stamp_to_ns(message.header.stamp), time.time_ns())

        def _on_tracker(self, message: Any) -> None:
            self.processed.add(stamp_to_ns(message.header.stamp))
            for status in message.status:
                if status.name == 'snake_tracker':
                    self.tracker = {v.key: v.value for v in status.values}

        def _on_info(self, message: Any) -> None:
            self.frame_bytes = int(message.width) * int(message.height) * 3  # rgb8

        def _on_jpeg(self, message: Any) -> None:
            self.jpeg_bytes[stamp_to_ns(message.header.stamp)] = len(message.data)

        def phase_started(self, names: tuple[str, ...], after_ns: int = 0) -> int | None:
            """System time of the first change into one of ``names`` after ``after_ns``."""
            return next((t for phase, t in self.phase_wall_ns
                         if phase in names and t >= after_ns), None)

        def reason_of(self, phase: str) -> str:
            return next((c.reason for c in reversed(self.changes) if c.phase == phase), '')

    return RobotProbe()


class Experiment:
    """The scripted run (see the module's docstring)."""

    def __init__(self, args: argparse.Namespace, probe: Any, executor: Any, stop: Any) -> None:
        self.args = args
        self.probe = probe
        self.executor = executor
        self.stop = stop
        self.result: dict[str, Any] = {'ok': False, 'events': []}

    def note(self, text: str) -> None:
        self.result['events'].append({'t': round(time.monotonic(), 3), 'what': text})
        print(f'PROBE {text}', flush=True)

    def wait(self, condition: Callable[[], Any], timeout: float) -> Any:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.stop.raise_if_requested()
            value = condition()
            if value:
                return value
            self.executor.spin_once(timeout_sec=0.02)
        return condition()

    def spin_for(self, seconds: float) -> None:
        self.wait(lambda: False, seconds)

    def call(self, client: Any, timeout: float = 5.0) -> tuple[bool, str]:
        if not self.wait(client.service_is_ready, timeout):
            return False, f'{client.srv_name} not available'
        future = client.call_async(self.probe.trigger.Request())
        if not self.wait(future.done, timeout):
            return False, f'{client.srv_name}: no answer within {timeout} s'
        response = future.result()
        return bool(response.success), str(response.message)

    def run(self) -> int:
        args, probe = self.args, self.probe
        ready = self.wait(lambda: probe.pressures and probe.processed, args.ready_timeout)
        if not ready:
            self.note(f'not ready after {args.ready_timeout} s (state: {bool(probe.pressures)},'
                      f' tracker: {bool(probe.processed)})')
            return 1
        self.note('ready')
        started = self.wait(lambda: probe.phase_started(('calibrate', 'touch', 'grasp')),
                            args.timeout)
        if not started:
            self.note(f'the supervisor did not start within {args.timeout} s')
            return 1
        self.note(f'run started ({probe.phase})')
        self.result['start_ns'] = started
        counters = read_counters(args.interface)
        clock = time.monotonic()
        if args.cut_phase:
            status = self.cut_and_restart()
            if status:
                return status
            counters = read_counters(args.interface)
            clock = time.monotonic()
        end = self.wait(lambda: probe.phase in TERMINAL, args.timeout)
        if not end:
            self.note(f'no end within {args.timeout} s (phase {probe.phase})')
            return 1
        self.spin_for(0.5)  # the last statuses and commands of the run
        after = read_counters(args.interface)
        seconds = time.monotonic() - clock
        since = self.result.get('restart_ns', started)
        until = probe.phase_started(TERMINAL, since) or time.time_ns()
        self.result.update(self.measure(since, until, counters, after, seconds))
        self.result['phase'] = probe.phase
        self.result['reason'] = probe.reason
        self.result['ok'] = True
        self.note(f'end: {probe.phase}')
        return 0

    def measure(self, since_ns: int, until_ns: int, before: dict[str, int],
                after: dict[str, int], seconds: float) -> dict[str, Any]:
        probe = self.probe
        figures = window_figures(probe.frames, probe.processed,
                                 probe.received['/fma/command'], since_ns, until_ns,
                                 probe.received['/contacts'])
        processed = [s for s in probe.processed if since_ns <= s <= until_ns]
        if self.args.compressed:
            image_bytes = sum(probe.jpeg_bytes.get(s, 0) for s in processed)
        else:
            image_bytes = (probe.frame_bytes or 0) * len(processed)
        sent = after['tx_bytes'] - before['tx_bytes']
        received = after['rx_bytes'] - before['rx_bytes']
        return {
            'figures': figures,
            'link': {'seconds': round(seconds, 3), 'robot_to_workstation_bytes': sent,
                     'workstation_to_robot_bytes': received,
                     'robot_to_workstation_mb_s': round(sent / seconds / 1e6, 3),
                     'workstation_to_robot_mb_s': round(received / seconds / 1e6, 3),
                     'packets_out': after['tx_packets'] - before['tx_packets']},
            'image_bytes_processed': image_bytes,
            'jpeg_bytes_median': (sorted(probe.jpeg_bytes.values())[len(probe.jpeg_bytes) // 2]
                                  if probe.jpeg_bytes else None),
            'tracker': dict(probe.tracker),
            'driver': dict(probe.driver),
        }

    def cut_and_restart(self) -> int:
        args, probe = self.args, self.probe
        phase = self.wait(lambda: probe.phase_started((args.cut_phase,)), args.timeout)
        if not phase:
            self.note(f'never in {args.cut_phase} (phase {probe.phase})')
            return 1
        self.spin_for(args.cut_after)
        if probe.phase != args.cut_phase:
            self.note(f'left {args.cut_phase} before the cut ({probe.phase})')
            return 1
        before = {'stale_commands': int(probe.driver.get('stale_commands', 0)),
                  'command_timeouts': int(probe.driver.get('command_timeouts', 0))}
        pressure = probe.pressures[-1][1] if probe.pressures else 0.0
        subprocess.run(['ip', 'link', 'set', args.interface, 'down'], check=True)
        cut = time.monotonic()
        self.note(f'link down in {args.cut_phase} at {pressure:.0f} Pa')
        self.spin_for(args.cut_for)
        subprocess.run(['ip', 'link', 'set', args.interface, 'up'], check=True)
        up = time.monotonic()
        self.note('link up')
        during = pressure_stats(probe.pressures, cut, up)
        vent_s = None if during['zero_from'] is None else round(during['zero_from'] - cut, 3)
        timeouts_at_up = int(probe.driver.get('command_timeouts', 0)) - before['command_timeouts']
        self.spin_for(args.settle)
        after = pressure_stats(probe.pressures, up)
        stale = int(probe.driver.get('stale_commands', 0)) - before['stale_commands']
        self.result['cut'] = {
            'phase': args.cut_phase, 'pressure_at_cut_pa': pressure,
            'seconds_down': round(up - cut, 3), 'vent_s': vent_s,
            'vent_bound_s': args.command_timeout + 0.5,
            'max_pa_while_down_after_vent': (
                None if during['zero_from'] is None else max(
                    (p for t, p in probe.pressures if during['zero_from'] <= t < up),
                    default=0.0)),
            'driver_command_timeouts': timeouts_at_up,
            'driver_holding_vented': probe.driver.get('holding_vented', ''),
            'max_pa_after_link_up': after['max_pa'], 'state_samples_after_link_up':
                after['samples'],
            'stale_commands_after_link_up': stale,
            'last_ignored': probe.driver.get('last_ignored', ''),
            'phase_after': probe.phase, 'reason_after': probe.reason_of('failed')
            or probe.reason,
        }
        self.note(f'vented {vent_s} s after the cut; after the link came back: '
                  f'{stale} stale commands ignored, at most {after["max_pa"]} Pa; '
                  f'supervisor {probe.phase}: {self.result["cut"]["reason_after"]}')
        restart_ns = time.time_ns()
        attempts = []
        deadline = time.monotonic() + args.restart_timeout
        while time.monotonic() < deadline:
            ok, message = self.call(probe.start_client)
            attempts.append(message)
            if ok:
                break
            if 'lost' in message:
                attempts.append('reinitialize: ' + self.call(probe.reinitialize_client)[1])
            self.spin_for(1.0)
        else:
            self.result['restart'] = {'ok': False, 'attempts': attempts}
            self.note(f'no restart: {attempts[-3:]}')
            return 1
        self.result['restart'] = {'ok': True, 'attempts': attempts}
        self.result['restart_ns'] = restart_ns
        self.note(f'restarted: {attempts[-1]}')
        return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='probe', description=__doc__.split('\n\n')[1])
    p.add_argument('--result', type=Path, required=True)
    p.add_argument('--interface', required=True)
    p.add_argument('--objects', required=True, help='tracked objects, comma separated')
    p.add_argument('--compressed', action='store_true')
    p.add_argument('--timeout', type=float, default=120.0)
    p.add_argument('--ready-timeout', type=float, default=60.0)
    p.add_argument('--cut-phase', default='')
    p.add_argument('--cut-after', type=float, default=1.0)
    p.add_argument('--cut-for', type=float, default=3.0)
    p.add_argument('--settle', type=float, default=5.0)
    p.add_argument('--command-timeout', type=float, default=1.0)
    p.add_argument('--restart-timeout', type=float, default=20.0)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(sys.argv[1:] if argv is None else argv)
    from rclpy.executors import SingleThreadedExecutor

    from grasp_runtime import StopRequestedError, ros_process

    status = 1
    with ros_process() as stop:
        probe = _make_probe([o for o in args.objects.split(',') if o], args.compressed)
        executor = SingleThreadedExecutor()
        executor.add_node(probe)
        experiment = Experiment(args, probe, executor, stop)
        try:
            status = experiment.run()
        except StopRequestedError:
            experiment.note('stopped by a signal')
            status = 130
        finally:
            if args.cut_phase:  # never leave the link down
                subprocess.run(['ip', 'link', 'set', args.interface, 'up'], check=False)
            experiment.result['exit'] = status
            args.result.write_text(json.dumps(experiment.result, indent=2) + '\n')
            executor.remove_node(probe)
            probe.destroy_node()
            executor.shutdown(timeout_sec=1.0)
    return status


if __name__ == '__main__':
    sys.exit(main())
