"""The whole graph as processes, closed loop on the simulator (each test a minute at most).

* ``demo`` (the installed executable): touch, then grasp_extract, succeed; slip succeeds
  through a retry; Ctrl-C stops it and everything it started.
* Killing the tracker mid-run makes the supervisor report ``failed``, command zero and call
  ``fma/vent``: the driver vents and the pressure falls.

Select them with ``-m integration`` (or leave them out with ``-m "not integration"``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import signal
import subprocess
import time

from ament_index_python.packages import get_package_share_directory
import pytest

from grasp_bringup.graph_options import parse_options
from grasp_bringup.plan import build_plan
from grasp_bringup.processes import installed_executable
from grasp_bringup.run_layout import directory_size

pytestmark = pytest.mark.integration


def gone(pid: int) -> bool:
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state == 'Z'


def eventually(condition, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def run_demo(tmp_path: Path, *args: str, timeout: float = 200.0) -> subprocess.CompletedProcess:
    return subprocess.run([installed_executable('grasp_bringup', 'demo'),
                           '--output', str(tmp_path / 'runs'), *args],
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def assert_nothing_left(run_dir: Path, scenario: str) -> dict:
    outcome = json.loads((run_dir / scenario / 'run.json').read_text())
    assert set(outcome['pids']) == {'bag_record', 'camera', 'driver', 'vision_control'}
    assert all(gone(pid) for pid in outcome['pids'].values()), outcome['pids']
    return outcome


def test_demo_runs_touch_then_grasp_extract_to_done(tmp_path):
    runs = tmp_path / 'runs'
    for day in range(1, 7):  # six earlier runs: with this one, two too many
        (runs / f'2020010{day}-120000').mkdir(parents=True)
        (runs / f'2020010{day}-120000' / 'demo.log').write_text('demo: run\n')
    (runs / 'mine').mkdir()  # not the demo's: stays
    result = run_demo(tmp_path, '--timeout', '90')
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    run_dir = (runs / 'latest').resolve()
    assert run_dir.parent == runs
    assert 'demo: removed 2 older runs beyond --keep-runs 5' in result.stdout
    assert sorted(p.name for p in runs.iterdir()) == [
        *(f'2020010{day}-120000' for day in range(3, 7)), run_dir.name, 'latest', 'mine']
    assert f'demo: {runs} holds 5 runs' in result.stdout
    assert 'demo: this run takes' in result.stdout
    figures = json.loads((run_dir / 'figures.json').read_text())
    assert figures['success'] is True
    assert set(figures['scenarios']) == {'touch', 'grasp_extract'}
    expected = {'touch': ['calibrate', 'touch'],
                'grasp_extract': ['calibrate', 'grasp', 'extract']}
    for scenario, phases in expected.items():
        own = json.loads((run_dir / scenario / 'figures.json').read_text())
        assert own['success'] is True and own['final_phase'] == 'done'
        assert [p['name'] for p in own['phases']] == phases
        assert all(p['ok'] for p in own['phases'])
        # tracking against the simulator's truth, in the closed loop
        for obj, tracked in own['tracking'].items():
            assert tracked['iou_mean'] >= 0.9, (scenario, obj, tracked)
            assert tracked['boundary_px_mean'] <= 1.0, (scenario, obj, tracked)
        assert own['contact_delay_frames'], 'no true contact in the recording'
        assert own['fps'] > 0 and own['latency_ms']['median'] > 0
        metadata = (run_dir / scenario / 'bag' / 'metadata.yaml').read_text()
        # the camera as JPEG (25 KB a frame), not raw (900 KB): a few MB, not hundreds
        assert 'name: /camera/image_raw/compressed' in metadata
        assert 'name: /camera/image_raw\n' not in metadata
        assert directory_size(run_dir / scenario / 'bag') < 60e6
        # the machine's load beside the figures
        load = json.loads((run_dir / scenario / 'run.json').read_text())['load']
        assert len(load['start']) == len(load['end']) == 3 and load['cpus'] >= 1
        assert own['load'] == load
        for picture in ('report.md', 'timeline.png', 'distances.png', 'tracking.png',
                        'snapshots.png', 'debug.mp4'):
            assert (run_dir / scenario / picture).stat().st_size > 0, picture
        outcome = assert_nothing_left(run_dir, scenario)
        assert outcome['phase'] == 'done' and not outcome['problems']
        # every process ended cleanly on SIGINT, none had to be killed (a node used to
        # exit with 1 when the signal caught it taking a message)
        assert set(outcome['exit_codes']) == set(outcome['pids'])
        assert all(code == 0 for code in outcome['exit_codes'].values()), outcome
    assert 'demo: success' in result.stdout


def test_slip_succeeds_through_a_retry(tmp_path):
    result = run_demo(tmp_path, '--scenario', 'slip', '--timeout', '120', '--no-video')
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    run_dir = (tmp_path / 'runs' / 'latest').resolve()
    figures = json.loads((run_dir / 'slip' / 'figures.json').read_text())
    phases = {p['name']: p for p in figures['phases']}
    assert figures['success'] is True
    assert phases['grasp']['attempts'] >= 2 and phases['extract']['ok']
    entered = {p['name']: p['entered'] for p in figures['details']['phases']}
    assert entered['extract'] >= 2  # the first lift slipped
    assert_nothing_left(run_dir, 'slip')


@pytest.mark.parametrize('presses', ['once', 'repeatedly'])
def test_ctrl_c_stops_the_demo_and_everything_it_started(tmp_path, presses):
    demo = subprocess.Popen([installed_executable('grasp_bringup', 'demo'), '--scenario',
                             'touch', '--output', str(tmp_path / 'runs')],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        seen = []
        deadline = time.monotonic() + 60
        for line in demo.stdout:
            seen.append(line)
            if ' calibrate' in line or time.monotonic() > deadline:
                break
        assert any(' calibrate' in line for line in seen), ''.join(seen)
        os.killpg(demo.pid, signal.SIGINT)
        if presses == 'repeatedly':  # an impatient user: Ctrl-C all through the shutdown
            deadline = time.monotonic() + 60
            while demo.poll() is None and time.monotonic() < deadline:
                os.killpg(demo.pid, signal.SIGINT)
                time.sleep(0.01)
        rest, _ = demo.communicate(timeout=60)
    finally:
        if demo.poll() is None:
            os.killpg(demo.pid, signal.SIGKILL)
            demo.wait()
    assert demo.returncode == 130, ''.join(seen) + rest
    assert 'interrupted' in rest
    run_dir = (tmp_path / 'runs' / 'latest').resolve()
    outcome = assert_nothing_left(run_dir, 'touch')
    assert outcome['phase'] not in ('done', 'failed')
    assert all(code == 0 for code in outcome['exit_codes'].values()), outcome['exit_codes']
    assert not (run_dir / 'touch' / 'report.md').exists()  # an interrupted run: no report


def test_killing_the_tracker_mid_run_vents_and_fails(node_processes, ros_graph, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    phase = ros_graph.record(String, '/supervisor/phase', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    states = ros_graph.record(JointState, '/fma/state')
    commands = ros_graph.record(JointState, '/fma/command')
    status = ros_graph.record(DiagnosticArray, '/supervisor/status')
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    plan = build_plan('touch', 0, lambda p: Path(get_package_share_directory(p)),
                      tmp_path / 'unused-bag', parse_options({'vision': 'separate'}))
    started = {}
    for spec in plan.nodes:
        if spec.name != 'bag_record':  # nothing to record here
            started[spec.name] = node_processes.start(
                spec.package, spec.executable, *spec.arguments, parameters=spec.parameters,
                params_files=spec.params_files)

    def pressure() -> float:
        return max(states.messages[-1].effort) if states.messages else 0.0

    # mid-run: the touch ramp is under way, beyond the calibration pulses (30 kPa)
    phase.wait_for(1, timeout=60, predicate=lambda m: m.data == 'touch')
    states.wait_for(1, timeout=20, predicate=lambda m: max(m.effort) > 50e3)
    assert phase.messages[-1].data == 'touch'
    started['snake_tracker'].process.send_signal(signal.SIGKILL)
    started['snake_tracker'].process.wait(timeout=10)
    killed = len(commands.messages), len(states.messages)
    phase.wait_for(1, timeout=15, predicate=lambda m: m.data == 'failed')
    # the supervisor commands zero and the driver vents: the measured pressure falls
    assert eventually(lambda: any(len(m.effort) and max(m.effort) == 0
                                  for m in commands.messages[killed[0]:]), 10)
    assert eventually(lambda: len(states.messages) > killed[1] and pressure() < 1e3, 10), \
        pressure()
    error = (2, b'\x02')  # DiagnosticStatus.ERROR (a byte in rclpy)
    failed = status.wait_for(1, timeout=10, predicate=lambda m: any(
        s.name == 'supervisor' and s.level in error for s in m.status))[-1]
    reason = {v.key: v.value for v in failed.status[0].values}.get('reason', '')
    assert reason, failed
    assert phase.messages[-1].data == 'failed' and pressure() < 1e3

    def vent_calls() -> int:  # the driver counts the vents it did, by reason
        return max((int(v.value) for m in diagnostics.messages for st in m.status
                    if st.name.startswith('driver') for v in st.values
                    if v.key == 'vent_vent_service'), default=0)

    assert eventually(lambda: vent_calls() >= 1, 10), 'the supervisor did not call fma/vent'
    node_processes.stop_all()
    assert not any(p.running() for p in node_processes.started)


def test_killing_the_one_vision_process_mid_grasp_leaves_the_driver_to_vent(
        node_processes, ros_graph, tmp_path):
    """vision_control is the tracker and the supervisor: killed (SIGKILL, no clean-up),
    nothing commands any more, and the driver vents on its command time-out (1 s). The
    graph had one publisher of /contacts, the tracker."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    phase = ros_graph.record(String, '/supervisor/phase', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    states = ros_graph.record(JointState, '/fma/state')
    plan = build_plan('grasp_extract', 0, lambda p: Path(get_package_share_directory(p)),
                      tmp_path / 'unused-bag')
    started = {}
    for spec in plan.nodes:
        if spec.name != 'bag_record':
            started[spec.name] = node_processes.start(
                spec.package, spec.executable, *spec.arguments, parameters=spec.parameters,
                params_files=spec.params_files)
    assert set(started) == {'camera', 'driver', 'vision_control'}
    phase.wait_for(1, timeout=60, predicate=lambda m: m.data == 'grasp')
    states.wait_for(1, timeout=20, predicate=lambda m: max(m.effort) > 20e3)
    publishers = ros_graph.helper.get_publishers_info_by_topic('/contacts')
    assert [p.node_name for p in publishers] == ['snake_tracker']
    started['vision_control'].process.send_signal(signal.SIGKILL)
    started['vision_control'].process.wait(timeout=10)
    killed_at = time.monotonic()
    assert eventually(lambda: max(states.messages[-1].effort) < 1e3, 10), \
        states.messages[-1].effort
    assert time.monotonic() - killed_at < 1.0 + 1.5  # the time-out, and the vent itself
    node_processes.stop_all()
