"""Children of the demo are always stopped, in order; run directories; the DDS environment."""

from __future__ import annotations

from datetime import datetime
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from grasp_bringup.processes import ChildProcess, ProcessGroup, stop_together
from grasp_bringup.run_layout import new_run_directory, point_latest
from grasp_common.dds import apply_dds_defaults, graph_domain

# A child that notes the signals it gets in a file, and ignores SIGINT if told to.
CHILD = r'''
import signal, sys, time
name, log, ignore = sys.argv[1], sys.argv[2], sys.argv[3] == 'ignore'
def note(signum, frame):
    with open(log, 'a') as f:
        f.write(f'{name} {signal.Signals(signum).name} {time.monotonic()}\n')
    if not (ignore and signum == signal.SIGINT):
        sys.exit(0)
signal.signal(signal.SIGINT, note)
signal.signal(signal.SIGTERM, note)
print('ready', flush=True)
while True:
    time.sleep(0.05)
'''


def wait_ready(child: ChildProcess, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while 'ready' not in child.output():
        assert time.monotonic() < deadline, child.output()
        time.sleep(0.02)


def gone(pid: int) -> bool:
    """Exited (a zombie waiting for a parent that does not reap counts as gone)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state == 'Z'


def test_a_child_that_ignores_sigint_is_terminated(tmp_path):
    log = tmp_path / 'signals.txt'
    child = ChildProcess('stubborn', [sys.executable, '-c', CHILD, 'stubborn', str(log),
                                      'ignore'], tmp_path / 'stubborn.log')
    wait_ready(child)
    code = child.stop(sigint_timeout=0.5, sigterm_timeout=5.0)
    assert code == 0 and not child.running()
    assert [line.split()[1] for line in log.read_text().splitlines()] == ['SIGINT', 'SIGTERM']


def test_a_child_that_ignores_everything_is_killed(tmp_path):
    child = ChildProcess('deaf', [sys.executable, '-c',
                                  'import signal, time\n'
                                  'for s in (signal.SIGINT, signal.SIGTERM):\n'
                                  '    signal.signal(s, signal.SIG_IGN)\n'
                                  'print("ready", flush=True)\n'
                                  'time.sleep(60)'], tmp_path / 'deaf.log')
    wait_ready(child)
    assert child.stop(sigint_timeout=0.3, sigterm_timeout=0.3) == -signal.SIGKILL


def test_stages_stop_in_order_and_the_recorder_last(tmp_path):
    log = tmp_path / 'signals.txt'
    group = ProcessGroup(tmp_path / 'logs')
    for name in ('bag_record', 'camera', 'supervisor', 'extra'):
        group.start(name, [sys.executable, '-c', CHILD, name, str(log), 'obey'])
    for child in group.children:
        wait_ready(child)
    codes = group.stop_all([('supervisor',), ('camera',), ('bag_record',)])
    assert codes == {'supervisor': 0, 'camera': 0, 'extra': 0, 'bag_record': 0}
    order = [line.split()[0] for line in log.read_text().splitlines()]
    assert order == ['supervisor', 'camera', 'extra', 'bag_record']
    assert not any(c.running() for c in group.children)


def test_children_die_with_a_demo_killed_outright(tmp_path):
    """SIGKILL leaves no chance to stop anything: the children get SIGTERM from the kernel."""
    parent = subprocess.Popen(
        [sys.executable, '-c',
         'import sys, time\n'
         'from grasp_bringup.processes import ChildProcess\n'
         f'child = ChildProcess("sleeper", ["sleep", "60"], {str(tmp_path / "c.log")!r})\n'
         'print(child.pid, flush=True)\n'
         'time.sleep(60)\n'],
        stdout=subprocess.PIPE, text=True)
    try:
        pid = int(parent.stdout.readline())
        assert not gone(pid)
        parent.kill()
        parent.wait(timeout=5)
        deadline = time.monotonic() + 5
        while not gone(pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert gone(pid)
    finally:
        parent.kill()
        parent.wait(timeout=5)


def test_stop_together_is_quick_for_well_behaved_children(tmp_path):
    log = tmp_path / 'signals.txt'
    children = [ChildProcess(f'n{i}', [sys.executable, '-c', CHILD, f'n{i}', str(log), 'obey'],
                             tmp_path / f'n{i}.log') for i in range(3)]
    for child in children:
        wait_ready(child)
    assert stop_together(children) == {'n0': 0, 'n1': 0, 'n2': 0}


def test_run_directories_are_new_and_latest_points_at_the_newest(tmp_path):
    now = datetime(2025, 1, 2, 3, 4, 5)
    first = new_run_directory(tmp_path, now)
    second = new_run_directory(tmp_path, now)
    assert (first.name, second.name) == ('20250102-030405', '20250102-030405-2')
    link = point_latest(tmp_path, first)
    assert link.resolve() == first.resolve() and not os.path.isabs(os.readlink(link))
    point_latest(tmp_path, second)
    assert (tmp_path / 'latest').resolve() == second.resolve()
    (tmp_path / 'other').mkdir()
    (tmp_path / 'other' / 'latest').mkdir()
    with pytest.raises(FileExistsError, match='not a symlink'):
        point_latest(tmp_path / 'other', second)


def test_dds_defaults_keep_what_the_user_set(tmp_path):
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'FASTDDS_DEFAULT_PROFILES_FILE': '/mine'}
    apply_dds_defaults(env, tmp_path / 'profile.xml')
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in env
    env = {}
    apply_dds_defaults(env, tmp_path / 'profile.xml')
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(tmp_path / 'profile.xml')


def test_a_set_domain_is_used_and_a_free_one_reserved_otherwise():
    with graph_domain({'ROS_DOMAIN_ID': '42'}) as chosen:
        assert chosen == 42
    env: dict[str, str] = {}
    with graph_domain(env) as first, graph_domain(dict(env, ROS_DOMAIN_ID='')) as second:
        assert env['ROS_DOMAIN_ID'] == str(first)
        assert 1 <= first <= 100 and 1 <= second <= 100 and first != second
    assert 'ROS_DOMAIN_ID' not in env
    with pytest.raises(ValueError, match='not a number'), graph_domain({'ROS_DOMAIN_ID': 'x'}):
        pass
