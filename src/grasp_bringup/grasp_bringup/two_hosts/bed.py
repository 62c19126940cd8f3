"""One run of the graph across two network namespaces: robot and workstation (no ROS here).

:func:`run` makes the namespaces (:class:`~grasp_bringup.two_hosts.netns.TwoHosts`), starts
in the robot's the valve-board emulator on a pty (``fake_valve_board``), the driver on the
serial backend, the simulated camera and the probe (:mod:`~grasp_bringup.two_hosts.probe`),
and in the workstation's the snake tracker, the contact monitor and, once the probe sees the
tracker over the link, the supervisor: the demo's plan of the scenario
(:func:`grasp_bringup.plan.build_plan`), each node the installed executable with its
package's and the scenario's parameter files, split by
:func:`~grasp_bringup.two_hosts.split.split_plan`. It waits for the probe to end, stops every
process (in the demo's order: supervisor, vision and camera, driver, board), reads both ends'
byte counters and removes the namespaces, also on a failure.

DDS in each namespace: discovery range SUBNET (the namespace's only networks are its loopback
and the link) plus ``ROS_STATIC_PEERS`` with the other host's address, and the multi-host
profile without its shared-memory transport (:func:`grasp_common.dds.without_shared_memory`):
the namespaces share this machine's ``/dev/shm``, so with shared memory on, a cut link might
cut nothing. ``profile='multi_host'`` runs the shipped profile as it is, to see what Fast DDS
does with it between two namespaces. Both namespaces get the host settings of
docs/deployment.md that are per namespace (:data:`HOST_SYSCTLS`: ``net.ipv4.ipfrag_time``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import re
import sys
import time
from typing import Any

from grasp_bringup.graph_options import parse_options
from grasp_bringup.plan import STOP_STAGES, build_plan, graph_environment
from grasp_bringup.processes import ProcessGroup, installed_executable, stop_together
from grasp_bringup.two_hosts.netns import LinkEmulation, TwoHosts
from grasp_bringup.two_hosts.split import ROBOT, WORKSTATION, host_environment, split_plan
from grasp_common.dds import PROFILES, without_shared_memory

PROFILE_CHOICES = ('udp_only', 'multi_host', 'udp_default_buffers')
#: Set in both namespaces, as docs/deployment.md asks of real hosts: an IP datagram whose
#: fragments are not all there after 2 s is dropped (the kernel keeps them 30 s; on a lossy
#: link the orphans of lost JPEG frames then filled the 4 MB reassembly memory in about 20 s
#: and every later frame was lost).
HOST_SYSCTLS = {'net.ipv4.ipfrag_time': '2'}


@dataclass(frozen=True)
class Cut:
    """Take the link down ``after_s`` into ``phase`` for ``for_s``; watch ``settle_s``."""

    phase: str = 'grasp'
    after_s: float = 1.0
    for_s: float = 3.0
    settle_s: float = 5.0


@dataclass(frozen=True)
class BedOptions:
    scenario: str = 'grasp_extract'
    seed: int = 0
    image_transport: str = 'compressed'
    emulation: LinkEmulation | None = None
    cut: Cut | None = None
    profile: str = 'udp_only'
    discovery: str = 'subnet'
    domain_id: int = 150
    timeout_s: float = 120.0
    command_timeout_s: float = 1.0
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    # in both namespaces: what docs/deployment.md asks of real hosts (kernel default 30 s)
    sysctls: Mapping[str, str] = field(default_factory=lambda: dict(HOST_SYSCTLS))
    udp_max_message: int | None = None  # the UDP transport's maxMessageSize, bytes

    def describe(self) -> str:
        parts = [self.scenario, f'{self.image_transport} images',
                 self.emulation.describe() if self.emulation else 'clean link']
        if self.cut:
            parts.append(f'link cut {self.cut.for_s:g} s, {self.cut.after_s:g} s into '
                         f'{self.cut.phase}')
        if self.profile != 'udp_only':
            parts.append(f'profile {self.profile}')
        if self.discovery != 'subnet':
            parts.append(f'discovery {self.discovery} + static peers')
        if self.udp_max_message:
            parts.append(f'UDP datagrams of at most {self.udp_max_message} bytes')
        parts += [f'{name}={value}' for name, value in self.sysctls.items()
                  if HOST_SYSCTLS.get(name) != value]
        return ', '.join(parts)


def _share_of(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package))


def bed_profile(profile: str, out_dir: Path, udp_max_message: int | None = None) -> Path:
    """The Fast DDS profile both sides run with: the shipped multi-host one without shared
    memory (``udp_only``, written into ``out_dir``), as it is (``multi_host``), or without
    shared memory and with the system's socket buffers (``udp_default_buffers``, to measure
    what the profile's buffers are for)."""
    if profile not in PROFILE_CHOICES:
        raise ValueError(f'profile {profile!r}: choose one of {", ".join(PROFILE_CHOICES)}')
    shipped = _share_of('grasp_bringup') / 'config' / PROFILES['multi_host']
    if profile == 'multi_host' and udp_max_message is None:
        return shipped
    text = shipped.read_text()
    if profile != 'multi_host':
        text = without_shared_memory(text)
    if udp_max_message is not None:
        text = re.sub(r'(<type>UDPv4</type>)',
                      rf'\1<maxMessageSize>{int(udp_max_message)}</maxMessageSize>', text)
    if profile == 'udp_default_buffers':
        text = re.sub(r'\s*<(send|receive)BufferSize>\d+</(send|receive)BufferSize>', '', text)
    path = out_dir / f'fastdds_two_hosts_{profile}.xml'
    path.write_text(text)
    return path


def _wait_for(condition: Callable[[], Any], timeout: float, why: str) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise TimeoutError(why)


def run(options: BedOptions, out_dir: Path, say: Callable[[str], None] = print,
        die_with_parent: bool = True) -> dict[str, Any]:
    """One run; what the probe measured (``probe``), both ends' counters (``counters``),
    the exit codes, and what of the bed was left after its removal (``leftovers``, [])."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    share = {p: _share_of(p) for p in ('grasp_bringup', 'fma_sim_camera', 'fma_gripper_driver',
                                       'grasp_vision_snakes', 'grasp_supervisor')}
    # The nodes as separate processes: the bed starts the supervisor on its own, once the
    # probe on the robot side sees the tracker and the driver.
    plan = build_plan(options.scenario, options.seed, share.__getitem__, out_dir / 'bag',
                      parse_options({'vision': 'separate'}))
    profile = bed_profile(options.profile, out_dir, options.udp_max_message)
    base = dict(os.environ)
    base.update(graph_environment(share.__getitem__, base))
    board_link = out_dir / 'board'
    overrides = {name: dict(values) for name, values in options.overrides.items()}
    overrides.setdefault('driver', {}).setdefault('command_timeout', options.command_timeout_s)
    nodes = split_plan(plan, options.image_transport, str(board_link), overrides)
    result: dict[str, Any] = {'options': options.describe(), 'scenario': options.scenario,
                              'image_transport': options.image_transport}
    probe_result = out_dir / 'probe.json'
    probe_result.unlink(missing_ok=True)
    bed = TwoHosts(options.emulation, log_dir=out_dir)
    with bed:
        env = {ROBOT: host_environment(base, bed.workstation.address, profile,
                                       options.domain_id, options.discovery),
               WORKSTATION: host_environment(base, bed.robot.address, profile,
                                             options.domain_id, options.discovery)}
        hosts = {ROBOT: bed.robot, WORKSTATION: bed.workstation}
        for host in hosts.values():
            for name, value in options.sysctls.items():
                bed.sysctl(host, name, value)
        groups = {role: ProcessGroup(out_dir / 'logs', env[role]) for role in hosts}

        def start(role: str, name: str, argv: list[str]) -> Any:
            command = hosts[role].command(argv)
            group = groups[role]
            child = group.start(name, command) if die_with_parent else _start_plain(
                group, name, command)
            return child

        counters_before = {role: host.counters() for role, host in hosts.items()}
        try:
            say(f'two hosts: robot {bed.robot.netns} ({bed.robot.address}), workstation '
                f'{bed.workstation.netns} ({bed.workstation.address}); '
                + (options.emulation.describe() if options.emulation else 'veth')
                + f'; {options.describe()}')
            start(ROBOT, 'fake_valve_board', [
                str(installed_executable('fma_gripper_driver', 'fake_valve_board')),
                '--link', str(board_link)])
            _wait_for(board_link.exists, 15.0, 'fake_valve_board made no pty')
            commands = {spec.name: spec.command(installed_executable(spec.package,
                                                                     spec.executable))
                        for specs in nodes.values() for spec in specs}
            for spec in nodes[ROBOT]:
                start(ROBOT, spec.name, commands[spec.name])
            probe_argv = [sys.executable, '-m', 'grasp_bringup.two_hosts.probe',
                          '--result', str(probe_result), '--interface', bed.robot.interface,
                          '--objects', ','.join(plan.objects),
                          '--timeout', str(options.timeout_s),
                          '--command-timeout', str(options.command_timeout_s)]
            if options.image_transport == 'compressed':
                probe_argv.append('--compressed')
            if options.cut:
                probe_argv += ['--cut-phase', options.cut.phase,
                               '--cut-after', str(options.cut.after_s),
                               '--cut-for', str(options.cut.for_s),
                               '--settle', str(options.cut.settle_s)]
            for spec in nodes[WORKSTATION]:
                if spec.name != 'supervisor':
                    start(WORKSTATION, spec.name, commands[spec.name])
            probe = start(ROBOT, 'probe', probe_argv)
            _wait_for(lambda: 'PROBE ready' in probe.output() or not probe.running(), 90.0,
                      'the probe never saw the tracker and the driver')
            if not probe.running():
                raise RuntimeError(f'the probe ended before the run: {probe.output()[-2000:]}')
            start(WORKSTATION, 'supervisor', commands['supervisor'])
            say('two hosts: graph up, supervisor started')
            deadline = time.monotonic() + options.timeout_s * (2.5 if options.cut else 1.2) + 30
            while probe.running() and time.monotonic() < deadline:
                time.sleep(0.2)
            for line in probe.output().splitlines():
                if line.startswith('PROBE '):
                    say('  ' + line[6:])
        finally:
            result['exit_codes'] = _stop(groups)
            result['counters'] = {role: _delta(counters_before[role], host.counters())
                                  for role, host in hosts.items()}
            if options.emulation is not None:
                lines = bed.stop_emulator().strip().splitlines()
                try:
                    result['emulator'] = json.loads(lines[-1]) if lines else None
                except ValueError:
                    result['emulator'] = {'output': lines[-5:]}
    result['leftovers'] = bed.leftovers()
    result['probe'] = (json.loads(probe_result.read_text()) if probe_result.is_file()
                       else None)
    return result


def _start_plain(group: ProcessGroup, name: str, command: list[str]) -> Any:
    """A child without code run before its executable (pytest runs threads)."""
    from grasp_runtime.processes import ChildProcess

    child = ChildProcess(name, command, group.log_dir / f'{name}.log', group.env,
                         die_with_parent=False)
    group.children.append(child)
    return child


def _stop(groups: Mapping[str, ProcessGroup]) -> dict[str, int]:
    """Every child of both hosts, in the demo's order (the probe and board last)."""
    children = {c.name: c for group in groups.values() for c in group.children}
    codes: dict[str, int] = {}
    for stage in (*STOP_STAGES, ('fake_valve_board', 'probe')):
        members = [children.pop(name) for name in stage if name in children]
        codes.update(stop_together(members, 8.0))
    codes.update(stop_together(list(children.values()), 8.0))
    return codes


def _delta(before: Mapping[str, int], after: Mapping[str, int]) -> dict[str, int]:
    return {name: after[name] - before[name] for name in after}
