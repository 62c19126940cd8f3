"""Two hosts on one machine: network namespaces joined by a veth pair (no ROS here).

``TwoHosts`` makes a "robot" and a "workstation" namespace, each with its loopback and one
end of a veth pair (10.231.0.1/24 and 10.231.0.2/24 by default). Nothing else is in them, so
DDS inside them reaches nothing but the other namespace, whatever its discovery range. With a
:class:`LinkEmulation` the pair becomes two pairs with a third namespace between them, where
:mod:`~grasp_bringup.two_hosts.link_emulator` forwards every Ethernet frame with a delay and
a loss rate (the kernels here have no ``netem``).

Everything it makes is named after this process (``grasp2h-<pid>x<n>-robot``, links
``g2h<pid>x<n>r``) and removed by :meth:`TwoHosts.remove` (the context manager's exit),
also after a failure; namespaces and links left by a process that died (its pid no longer
runs) are removed by :func:`remove_stale`, which :meth:`TwoHosts.create` calls first.

Needs root and iproute2's ``ip``; :func:`unavailable` says why not, for a test to skip.
"""

from __future__ import annotations

from collections.abc import Sequence
import contextlib
from dataclasses import dataclass
import itertools
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import time

NETNS_PREFIX = 'grasp2h-'
LINK_PREFIX = 'g2h'
SUBNET = '10.231.0'
ROLES = ('robot', 'workstation')
COUNTERS = ('rx_bytes', 'tx_bytes', 'rx_packets', 'tx_packets', 'rx_dropped', 'tx_dropped')
_NAME = re.compile(rf'^{NETNS_PREFIX}(\d+)x\d+-')
_LINK = re.compile(rf'^{LINK_PREFIX}(\d+)x\d+[a-z]+\d?$')
_serial = itertools.count(1)


class NetnsError(RuntimeError):
    """An ``ip`` command failed; the message has its output."""


def unavailable() -> str | None:
    """Why namespaces cannot be made here (for a skip), or None when they can."""
    if not sys.platform.startswith('linux'):
        return 'network namespaces need Linux'
    if os.geteuid() != 0:
        return 'making network namespaces needs root (ip netns add)'
    if shutil.which('ip') is None:
        return 'no ip command (iproute2) on PATH'
    name = f'{NETNS_PREFIX}{os.getpid()}x0-check'
    made = subprocess.run(['ip', 'netns', 'add', name], capture_output=True, text=True,
                          check=False)
    subprocess.run(['ip', 'netns', 'del', name], capture_output=True, check=False)
    if made.returncode != 0:
        return f'ip netns add failed: {made.stderr.strip() or made.returncode}'
    return None


def ip(*arguments: str, netns: str | None = None, check: bool = True) -> str:
    """Run ``ip [-n NETNS] ARGUMENTS``; its output (NetnsError when it fails and ``check``)."""
    command = ['ip', *(['-n', netns] if netns else []), *arguments]
    result = subprocess.run(command, capture_output=True, text=True, check=False, timeout=20)
    if check and result.returncode != 0:
        raise NetnsError(f'{" ".join(command)}: {result.stderr.strip() or result.returncode}')
    return result.stdout


def namespaces() -> list[str]:
    """The names of every network namespace ``ip netns`` knows."""
    return [line.split()[0] for line in ip('netns', 'list', check=False).splitlines()
            if line.strip()]


def links(netns: str | None = None) -> list[str]:
    """The names of the network interfaces (of ``netns``, else of this namespace)."""
    names = []
    for line in ip('-o', 'link', 'show', netns=netns, check=False).splitlines():
        parts = line.split(':', 2)
        if len(parts) >= 2:
            names.append(parts[1].strip().split('@')[0])
    return names


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale() -> list[str]:
    """Remove the namespaces and links of test beds whose process no longer runs; their
    names. A running bed (of this or another process) is left alone."""
    removed = []
    for name in namespaces():
        match = _NAME.match(name)
        if match and not _alive(int(match.group(1))):
            ip('netns', 'del', name, check=False)
            removed.append(name)
    for name in links():
        match = _LINK.match(name)
        if match and not _alive(int(match.group(1))):
            ip('link', 'del', name, check=False)
            removed.append(name)
    return removed


@dataclass(frozen=True)
class Host:
    """One side of the test bed: its namespace, its end of the link and address."""

    role: str
    netns: str
    interface: str
    address: str

    def command(self, argv: Sequence[str | Path]) -> list[str]:
        """``argv`` run inside this host's namespace (``ip netns exec`` execs it: the pid,
        and so the signals, are the program's own)."""
        return ['ip', 'netns', 'exec', self.netns, *(str(a) for a in argv)]

    def counters(self) -> dict[str, int]:
        """The kernel's counters of this host's end of the link (``/sys/class/net/<if>/
        statistics`` as seen inside the namespace)."""
        script = '; '.join(f'cat /sys/class/net/{self.interface}/statistics/{name}'
                           for name in COUNTERS)
        result = subprocess.run(self.command(['sh', '-c', script]), capture_output=True,
                                text=True, check=False, timeout=20)
        values = result.stdout.split()
        if result.returncode != 0 or len(values) != len(COUNTERS):
            raise NetnsError(f'counters of {self.interface} in {self.netns}: '
                             f'{result.stderr.strip()}')
        return dict(zip(COUNTERS, (int(v) for v in values), strict=True))


@dataclass(frozen=True)
class LinkEmulation:
    """Delay (each way) and loss (each way, per Ethernet frame) on the link; with
    ``drop_multicast`` no multicast frame crosses it."""

    delay_ms: float = 0.0
    loss: float = 0.0
    seed: int = 1
    drop_multicast: bool = False

    def __post_init__(self) -> None:
        if self.delay_ms < 0 or not 0.0 <= self.loss < 1.0:
            raise ValueError(f'delay {self.delay_ms} ms, loss {self.loss}: need delay >= 0 '
                             'and 0 <= loss < 1')

    def describe(self) -> str:
        text = f'{self.delay_ms:g} ms delay and {self.loss:.1%} loss each way'
        return text + (', no multicast' if self.drop_multicast else '')


class TwoHosts:
    """The robot and the workstation namespaces; ``with TwoHosts() as bed: ...``."""

    def __init__(self, emulation: LinkEmulation | None = None, subnet: str = SUBNET,
                 log_dir: Path | None = None) -> None:
        self.emulation = emulation
        self.log_dir = Path(log_dir) if log_dir is not None else None
        tag = f'{os.getpid()}x{next(_serial)}'
        self.tag = tag
        self.robot = Host('robot', f'{NETNS_PREFIX}{tag}-robot', f'{LINK_PREFIX}{tag}r',
                          f'{subnet}.1')
        self.workstation = Host('workstation', f'{NETNS_PREFIX}{tag}-workstation',
                                f'{LINK_PREFIX}{tag}w', f'{subnet}.2')
        self.link_netns = f'{NETNS_PREFIX}{tag}-link'
        self.link_interfaces = (f'{LINK_PREFIX}{tag}lr', f'{LINK_PREFIX}{tag}lw')
        self.emulator: subprocess.Popen | None = None
        self.emulator_log: Path | None = None
        self.made: list[str] = []  # namespaces made, in order

    # ---- life cycle ----------------------------------------------------------------------

    def __enter__(self) -> TwoHosts:
        try:
            self.create()
        except BaseException:
            self.remove()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.remove()

    @property
    def hosts(self) -> tuple[Host, Host]:
        return self.robot, self.workstation

    def create(self) -> None:
        """Make the namespaces and the link, addresses up (removes stale beds first)."""
        remove_stale()
        for host in self.hosts:
            self._add_netns(host.netns)
            ip('link', 'set', 'lo', 'up', netns=host.netns)
        if self.emulation is None:
            self._veth(self.robot.interface, self.robot.netns,
                       self.workstation.interface, self.workstation.netns)
        else:
            self._add_netns(self.link_netns)
            ip('link', 'set', 'lo', 'up', netns=self.link_netns)
            left, right = self.link_interfaces
            self._veth(self.robot.interface, self.robot.netns, left, self.link_netns)
            self._veth(self.workstation.interface, self.workstation.netns, right,
                       self.link_netns)
            for name in self.link_interfaces:
                ip('link', 'set', name, 'promisc', 'on', netns=self.link_netns)
        for host in self.hosts:
            ip('addr', 'add', f'{host.address}/24', 'dev', host.interface, netns=host.netns)
            ip('link', 'set', host.interface, 'up', netns=host.netns)
        if self.emulation is not None:
            self._start_emulator()

    def _add_netns(self, name: str) -> None:
        ip('netns', 'add', name)
        self.made.append(name)

    def _veth(self, a: str, netns_a: str, b: str, netns_b: str) -> None:
        ip('link', 'add', a, 'type', 'veth', 'peer', 'name', b)
        ip('link', 'set', a, 'netns', netns_a)
        ip('link', 'set', b, 'netns', netns_b)
        if netns_b == self.link_netns:  # the emulator's ends: up at once, no address
            ip('link', 'set', b, 'up', netns=netns_b)

    def _start_emulator(self) -> None:
        assert self.emulation is not None
        left, right = self.link_interfaces
        log_dir = self.log_dir or Path('/tmp')
        log_dir.mkdir(parents=True, exist_ok=True)
        self.emulator_log = log_dir / f'link_emulator-{self.tag}.log'
        command = ['ip', 'netns', 'exec', self.link_netns, sys.executable, '-m',
                   'grasp_bringup.two_hosts.link_emulator', 'forward', left, right,
                   '--delay-ms', str(self.emulation.delay_ms),
                   '--loss', str(self.emulation.loss), '--seed', str(self.emulation.seed),
                   *(['--drop-multicast'] if self.emulation.drop_multicast else [])]
        with open(self.emulator_log, 'wb') as log:
            self.emulator = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT,
                                             stdin=subprocess.DEVNULL, start_new_session=True)
        deadline = time.monotonic() + 15.0
        while 'forwarding' not in self.emulator_log.read_text(errors='replace'):
            if self.emulator.poll() is not None or time.monotonic() > deadline:
                raise NetnsError('the link emulator did not start: '
                                 + self.emulator_log.read_text(errors='replace')[-2000:])
            time.sleep(0.05)

    def stop_emulator(self) -> str:
        """Stop the link emulator; its output (the last line is its counts, JSON)."""
        if self.emulator is None:
            return ''
        if self.emulator.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.emulator.pid, 2)
            try:
                self.emulator.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.emulator.pid, 9)
                self.emulator.wait(timeout=5.0)
        self.emulator = None
        assert self.emulator_log is not None
        return self.emulator_log.read_text(errors='replace')

    def remove(self) -> None:
        """Remove everything this bed made (what is already gone is skipped)."""
        with contextlib.suppress(Exception):
            self.stop_emulator()
        present = set(namespaces())
        for name in reversed(self.made):
            if name in present:
                ip('netns', 'del', name, check=False)
        self.made = []
        interfaces = {self.robot.interface, self.workstation.interface, *self.link_interfaces}
        for name in set(links()) & interfaces:  # a pair made but never moved
            ip('link', 'del', name, check=False)

    def leftovers(self) -> list[str]:
        """What of this bed still exists (namespaces, links in this namespace)."""
        mine = [n for n in namespaces() if n.startswith(f'{NETNS_PREFIX}{self.tag}-')]
        return mine + [n for n in links() if n.startswith(f'{LINK_PREFIX}{self.tag}')]

    def sysctl(self, host: Host, name: str, value: str) -> None:
        """Set a network sysctl of one host's namespace (``net.ipv4.ipfrag_time`` ...):
        only namespaced ones, which leave this machine's own settings alone."""
        path = '/proc/sys/' + name.replace('.', '/')
        result = subprocess.run(host.command(['sh', '-c', f'echo {value} > {path}']),
                                capture_output=True, text=True, check=False, timeout=20)
        if result.returncode != 0:
            raise NetnsError(f'sysctl {name}={value} in {host.netns}: {result.stderr.strip()}')

    # ---- the link ------------------------------------------------------------------------

    def set_link(self, up: bool) -> None:
        """Bring the robot's end of the link up or down (a cable pulled at the robot)."""
        ip('link', 'set', self.robot.interface, 'up' if up else 'down', netns=self.robot.netns)
