"""The graph across two hosts: network namespaces "robot" and "workstation" joined by a veth
pair (issue 18; docs/deployment.md). Needs root and iproute2; skipped with the reason where
namespaces cannot be made. ``pytest -m two_hosts`` selects these tests.

Speed is not asserted here (``bench/two_hosts.py`` measures it): the task's success, that the
camera's bytes crossed the link, the vent after a cut within the command time-out + 0.5 s,
that nothing inflates when the link comes back although queued commands arrive, and that
nothing of the test bed is left behind.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from grasp_bringup.two_hosts import netns
from grasp_bringup.two_hosts.bed import BedOptions, Cut, run
from grasp_bringup.two_hosts.probe import ZERO_PA

pytestmark = [pytest.mark.integration, pytest.mark.two_hosts]
COMMAND_TIMEOUT_S = 1.0


@pytest.fixture(scope='module')
def namespaces_possible():
    reason = netns.unavailable()
    if reason:
        pytest.skip(f'no two-host test bed here: {reason}')


def _nothing_left(result: dict) -> None:
    assert result['leftovers'] == []
    mine = [n for n in netns.namespaces() if n.startswith(f'{netns.NETNS_PREFIX}{os.getpid()}x')]
    assert mine == []
    assert [n for n in netns.links() if n.startswith(f'{netns.LINK_PREFIX}{os.getpid()}x')] == []
    assert all(code is not None for code in result['exit_codes'].values())


def test_grasp_across_two_hosts_vents_on_a_cut_link_and_completes_after_a_restart(
        namespaces_possible, tmp_path, ros_domain_id):
    options = BedOptions(scenario='grasp_extract', image_transport='compressed',
                         cut=Cut(phase='grasp', after_s=2.0, for_s=3.0, settle_s=5.0),
                         domain_id=ros_domain_id, timeout_s=90.0,
                         command_timeout_s=COMMAND_TIMEOUT_S)
    result = run(options, tmp_path, die_with_parent=False)
    probe = result['probe']
    assert probe is not None, result
    summary = json.dumps({k: v for k, v in probe.items() if k != 'driver'}, indent=1)
    assert probe['exit'] == 0 and probe['ok'], summary

    # the robot side was safe on its own: the driver vented on its command time-out
    cut = probe['cut']
    assert cut['pressure_at_cut_pa'] > 5_000.0, summary  # there was something to vent
    assert cut['vent_s'] is not None, summary
    assert cut['vent_s'] <= COMMAND_TIMEOUT_S + 0.5, summary
    assert cut['max_pa_while_down_after_vent'] < ZERO_PA, summary
    assert cut['driver_command_timeouts'] == 1, summary
    # the supervisor, cut off from its images, reported the stall and failed
    assert cut['phase_after'] == 'failed', summary
    assert 'no /snakes/finger1 for' in cut['reason_after'], summary
    # back: what the supervisor sent during the cut arrived and was ignored, nothing inflated
    assert cut['stale_commands_after_link_up'] >= 1, summary
    assert cut['last_ignored'].startswith('its stamp is'), summary
    assert cut['state_samples_after_link_up'] > 100, summary
    assert cut['max_pa_after_link_up'] < ZERO_PA, summary
    # a new start completed the task
    assert probe['restart']['ok'], summary
    assert probe['phase'] == 'done', summary

    # the camera's JPEG frames crossed the veth: more bytes left the robot than the frames
    # the workstation's tracker processed in that run hold
    figures = probe['figures']
    assert figures['frames_processed'] > 150, summary
    assert probe['jpeg_bytes_median'] > 5_000, summary
    assert probe['image_bytes_processed'] > figures['frames_processed'] * 5_000, summary
    assert probe['link']['robot_to_workstation_bytes'] > probe['image_bytes_processed'], summary
    sent, received = result['counters']['robot']['tx_bytes'], \
        result['counters']['workstation']['rx_bytes']
    assert received > probe['image_bytes_processed'] and received <= sent, result['counters']
    _nothing_left(result)


def _check(bed: netns.TwoHosts) -> dict:
    server = subprocess.Popen(bed.workstation.command(
        [sys.executable, '-m', 'grasp_bringup.two_hosts.link_emulator', 'check-server']),
        stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        assert server.stdout.readline().startswith('echoing')
        out = subprocess.run(bed.robot.command(
            [sys.executable, '-m', 'grasp_bringup.two_hosts.link_emulator', 'check-client',
             bed.workstation.address, '--count', '1000', '--interval-ms', '1']),
            capture_output=True, text=True, timeout=30, check=True)
        return json.loads(out.stdout)
    finally:
        server.terminate()
        server.wait(timeout=5)


def test_the_link_emulator_delays_and_drops_what_crosses_it(namespaces_possible, tmp_path):
    """No netem here: the user-space bridge between the namespaces is what the bench's
    delay and loss figures rest on, so it is shown to do what it says."""
    with netns.TwoHosts(log_dir=tmp_path) as bed:
        plain = _check(bed)
    assert plain['lost_share'] == 0.0 and plain['rtt_ms']['min'] < 5.0
    emulation = netns.LinkEmulation(delay_ms=5.0, loss=0.05, seed=3)
    with netns.TwoHosts(emulation, log_dir=tmp_path) as bed:
        emulated = _check(bed)
        counts = json.loads(bed.stop_emulator().strip().splitlines()[-1])
    assert emulated['rtt_ms']['min'] >= 2 * 5.0  # 5 ms each way
    # 1 - 0.95^2 = 9.75 % of the round trips; 1000 of them: well within 4 to 17 %
    assert 0.04 <= emulated['lost_share'] <= 0.17, emulated
    assert all(way['dropped'] > 0 and way['forwarded'] > 0 for way in counts['ways'].values())
    assert bed.leftovers() == []


def test_stale_beds_are_removed_and_live_ones_kept(namespaces_possible):
    dead = subprocess.Popen(['true'])
    dead.wait()
    stale = f'{netns.NETNS_PREFIX}{dead.pid}x1-robot'
    live = f'{netns.NETNS_PREFIX}{os.getpid()}x999-robot'
    try:
        netns.ip('netns', 'add', stale)
        netns.ip('netns', 'add', live)
        removed = netns.remove_stale()
        assert stale in removed and live not in removed
        assert live in netns.namespaces() and stale not in netns.namespaces()
    finally:
        for name in (stale, live):
            netns.ip('netns', 'del', name, check=False)


COUNT_CHATTER = """
import time
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('count_chatter')
heard = []
node.create_subscription(String, 'chatter', heard.append, 10)
deadline = time.monotonic() + 15.0
while time.monotonic() < deadline and len(heard) < 20:
    rclpy.spin_once(node, timeout_sec=0.1)
print(len(heard))
"""


def test_the_static_peer_finds_the_other_host_where_multicast_does_not_cross(
        namespaces_possible, tmp_path, ros_domain_id):
    """Why ROS_STATIC_PEERS beside SUBNET: on a link that carries no multicast (the
    emulator drops it) SUBNET alone discovers nothing, the static peer does."""
    from grasp_bringup.two_hosts.bed import bed_profile
    from grasp_bringup.two_hosts.split import host_environment
    from grasp_runtime.processes import installed_executable

    profile = bed_profile('udp_only', tmp_path)
    heard = {}
    for peers in (False, True):
        with netns.TwoHosts(netns.LinkEmulation(drop_multicast=True), log_dir=tmp_path) as bed:
            env = {host.role: host_environment(os.environ, other.address, profile,
                                               ros_domain_id)
                   for host, other in ((bed.robot, bed.workstation),
                                       (bed.workstation, bed.robot))}
            if not peers:
                for role_env in env.values():
                    del role_env['ROS_STATIC_PEERS']
            talker = subprocess.Popen(
                bed.robot.command([installed_executable('grasp_testing', 'talker')]),
                env=env['robot'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True)
            try:
                out = subprocess.run(bed.workstation.command([sys.executable, '-c',
                                                              COUNT_CHATTER]),
                                     env=env['workstation'], capture_output=True, text=True,
                                     timeout=40, check=True)
            finally:
                talker.send_signal(2)
                talker.wait(timeout=10)
            counts = json.loads(bed.stop_emulator().strip().splitlines()[-1])
            heard[peers] = int(out.stdout.strip())
            assert all(way['multicast_dropped'] > 0 for way in counts['ways'].values())
        assert bed.leftovers() == []
    assert heard == {False: 0, True: 20}, heard


def test_where_namespaces_cannot_be_made_the_reason_is_given(monkeypatch):
    monkeypatch.setattr(netns.sys, 'platform', 'linux')
    monkeypatch.setattr(netns.os, 'geteuid', lambda: 1000)
    assert netns.unavailable() == 'making network namespaces needs root (ip netns add)'
    monkeypatch.setattr(netns.os, 'geteuid', lambda: 0)
    monkeypatch.setattr(netns.shutil, 'which', lambda name: None)
    assert netns.unavailable() == 'no ip command (iproute2) on PATH'
