"""Delay and loss on a link where the kernel has no ``netem`` (no ROS here).

    python -m grasp_bringup.two_hosts.link_emulator forward IF_A IF_B [--delay-ms 2]
        [--loss 0.01] [--seed 1] [--drop-multicast]
    python -m grasp_bringup.two_hosts.link_emulator check-server [--port 47999]
    python -m grasp_bringup.two_hosts.link_emulator check-client ADDRESS [--port 47999]
        [--count 2000] [--interval-ms 1]

``forward`` is a two-port Ethernet bridge in user space: it reads every frame arriving on
either interface (``AF_PACKET``), drops each with probability ``loss`` and sends the others
out of the other interface ``delay`` later, in order. The test bed runs it in a namespace of
its own between the robot and the workstation (:class:`~grasp_bringup.two_hosts.netns.
TwoHosts` with a :class:`~grasp_bringup.two_hosts.netns.LinkEmulation`), so both directions
see the delay and the loss, as ``tc qdisc add ... netem delay 2ms loss 1%`` on both ends would.
``--drop-multicast`` drops every multicast frame (broadcast, which ARP needs, passes): a
network that does not carry multicast, as many Wi-Fi and switched networks do not, where
DDS's multicast discovery finds nothing.
It runs at real-time priority (``SCHED_FIFO``, when allowed; it uses a few per cent of a core):
a wire does not wait for the CPU, and on a busy machine a bridge at normal priority waited
several milliseconds for it at every frame, which is delay nobody asked for.
It prints ``forwarding ...`` once ready and, when stopped (SIGINT, SIGTERM), one JSON line of
counts: frames forwarded and dropped each way, send errors, and the frames the kernel dropped
because this process was too slow (``kernel_drops``, which would be loss beyond the one asked
for). A UDP checksum left for the NIC (veth offloads it) is set to 0 ("none", valid for IPv4)
before forwarding, as the frame read here does not carry it yet.

``check-server`` / ``check-client`` measure what the link does: the client sends ``count``
numbered UDP datagrams, the server echoes them, and the client prints one JSON line with the
share lost on the round trip and the round-trip times (median, p95, min): with the emulator at
delay D and loss L, the round trip takes at least 2 D and loses about 1 - (1 - L)^2.
"""

from __future__ import annotations

import argparse
from collections import deque
import json
import os
import random
import select
import signal
import socket
import struct
import sys
import time

ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4
SOL_PACKET = 263
PACKET_STATISTICS = 6
BUFFER_BYTES = 32 * 1024 * 1024
MAX_FRAME = 65_600
CHECK_PORT = 47_999


def clear_udp_checksum(frame: bytes) -> bytes:
    """The frame with the UDP checksum of an IPv4 UDP datagram's first fragment set to 0
    (no checksum); any other frame unchanged."""
    if len(frame) < 14 + 20 + 8 or frame[12:14] != b'\x08\x00':
        return frame
    header_length = (frame[14] & 0x0F) * 4
    fragment_offset = struct.unpack_from('!H', frame, 14 + 6)[0] & 0x1FFF
    if frame[14 + 9] != 17 or fragment_offset != 0 or len(frame) < 14 + header_length + 8:
        return frame
    at = 14 + header_length + 6
    return frame[:at] + b'\x00\x00' + frame[at + 2:]


class Direction:
    """One way through the bridge: frames read on ``source``, sent on ``target``."""

    def __init__(self, name: str, source: socket.socket, target: socket.socket) -> None:
        self.name = name
        self.source = source
        self.target = target
        self.queue: deque[tuple[float, bytes]] = deque()
        self.forwarded = 0
        self.dropped = 0
        self.send_errors = 0
        self.multicast_dropped = 0


def _packet_socket(interface: str) -> socket.socket:
    sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    sock.bind((interface, 0))
    for force, plain in ((getattr(socket, 'SO_RCVBUFFORCE', 33), socket.SO_RCVBUF),
                         (getattr(socket, 'SO_SNDBUFFORCE', 32), socket.SO_SNDBUF)):
        try:
            sock.setsockopt(socket.SOL_SOCKET, force, BUFFER_BYTES)
        except OSError:
            sock.setsockopt(socket.SOL_SOCKET, plain, BUFFER_BYTES)
    sock.setblocking(False)
    return sock


def _kernel_drops(sock: socket.socket) -> int:
    try:
        _packets, drops = struct.unpack('II', sock.getsockopt(SOL_PACKET, PACKET_STATISTICS, 8))
    except OSError:
        return -1
    return drops


def is_multicast(frame: bytes) -> bool:
    """Whether the frame goes to a multicast MAC address (not broadcast)."""
    return len(frame) >= 6 and bool(frame[0] & 1) and frame[:6] != b'\xff' * 6


def forward(interface_a: str, interface_b: str, delay_s: float, loss: float,
            seed: int, drop_multicast: bool = False) -> dict:
    """Bridge the two interfaces until SIGINT or SIGTERM; the counts."""
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    priority = 'normal priority'
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
        priority = 'SCHED_FIFO 10'
    except (AttributeError, OSError) as error:
        priority = f'normal priority ({error})'
    a, b = _packet_socket(interface_a), _packet_socket(interface_b)
    ways = {a.fileno(): Direction(f'{interface_a}>{interface_b}', a, b),
            b.fileno(): Direction(f'{interface_b}>{interface_a}', b, a)}
    rng = random.Random(seed)
    print(f'forwarding {interface_a} <-> {interface_b}: {delay_s * 1000:g} ms delay, '
          f'{loss:.2%} loss each way{", no multicast" if drop_multicast else ""}, {priority}',
          flush=True)
    while not stop:
        now = time.monotonic()
        due = min((w.queue[0][0] for w in ways.values() if w.queue), default=now + 0.1)
        try:
            readable, _, _ = select.select([a, b], [], [], max(0.0, due - now))
        except InterruptedError:
            continue
        now = time.monotonic()
        for sock in readable:
            way = ways[sock.fileno()]
            for _ in range(256):
                try:
                    frame, address = sock.recvfrom(MAX_FRAME)
                except (BlockingIOError, InterruptedError):
                    break
                if address[2] == PACKET_OUTGOING:  # what this process sent on it
                    continue
                if drop_multicast and is_multicast(frame):
                    way.multicast_dropped += 1
                    continue
                if loss and rng.random() < loss:
                    way.dropped += 1
                    continue
                way.queue.append((now + delay_s, clear_udp_checksum(frame)))
        now = time.monotonic()
        for way in ways.values():
            while way.queue and way.queue[0][0] <= now:
                _, frame = way.queue.popleft()
                try:
                    way.target.send(frame)
                    way.forwarded += 1
                except OSError:
                    way.send_errors += 1
    kernel_drops = sum(max(_kernel_drops(s), 0) for s in (a, b))
    return {'delay_ms': delay_s * 1000, 'loss': loss, 'kernel_drops': kernel_drops,
            'priority': priority,
            'ways': {w.name: {'forwarded': w.forwarded, 'dropped': w.dropped,
                              'send_errors': w.send_errors, 'queued_at_stop': len(w.queue),
                              'multicast_dropped': w.multicast_dropped}
                     for w in ways.values()}}


def check_server(port: int) -> None:
    """Echo every UDP datagram to its sender until SIGINT or SIGTERM."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(('0.0.0.0', port))
    sock.settimeout(0.2)
    running = [True]
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: running.clear())
    print(f'echoing on udp {port}', flush=True)
    while running:
        try:
            data, sender = sock.recvfrom(2048)
        except (TimeoutError, InterruptedError):
            continue
        sock.sendto(data, sender)


def check_client(address: str, port: int, count: int, interval_s: float,
                 wait_s: float = 1.0) -> dict:
    """Send ``count`` numbered datagrams, one every ``interval_s``; loss and round trips."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setblocking(False)
    sent: dict[int, float] = {}
    rtts: list[float] = []

    def receive() -> None:
        while True:
            try:
                data = sock.recv(2048)
            except BlockingIOError:
                return
            number = struct.unpack_from('!I', data)[0]
            if number in sent:
                rtts.append(time.monotonic() - sent.pop(number))

    start = time.monotonic()
    for number in range(count):
        while time.monotonic() < start + number * interval_s:
            select.select([sock], [], [], max(0.0, start + number * interval_s
                                               - time.monotonic()))
            receive()
        sent[number] = time.monotonic()
        sock.sendto(struct.pack('!I', number) + b'\0' * 196, (address, port))
    deadline = time.monotonic() + wait_s
    while sent and time.monotonic() < deadline:
        select.select([sock], [], [], 0.01)
        receive()
    rtts.sort()

    def ms(q: float) -> float | None:
        return round(rtts[min(len(rtts) - 1, int(q * len(rtts)))] * 1000, 3) if rtts else None

    return {'sent': count, 'received': len(rtts), 'lost_share': round(1 - len(rtts) / count, 4),
            'rtt_ms': {'min': ms(0.0), 'median': ms(0.5), 'p95': ms(0.95)}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='link_emulator', description=__doc__.split('\n\n')[1])
    commands = parser.add_subparsers(dest='command', required=True)
    bridge = commands.add_parser('forward', help='bridge two interfaces with delay and loss')
    bridge.add_argument('interface_a')
    bridge.add_argument('interface_b')
    bridge.add_argument('--delay-ms', type=float, default=0.0)
    bridge.add_argument('--loss', type=float, default=0.0)
    bridge.add_argument('--seed', type=int, default=1)
    bridge.add_argument('--drop-multicast', action='store_true')
    server = commands.add_parser('check-server', help='echo UDP datagrams')
    server.add_argument('--port', type=int, default=CHECK_PORT)
    client = commands.add_parser('check-client', help='measure loss and round trips')
    client.add_argument('address')
    client.add_argument('--port', type=int, default=CHECK_PORT)
    client.add_argument('--count', type=int, default=2000)
    client.add_argument('--interval-ms', type=float, default=1.0)
    args = parser.parse_args(argv)
    if args.command == 'forward':
        if args.delay_ms < 0 or not 0 <= args.loss < 1:
            parser.error('need --delay-ms >= 0 and 0 <= --loss < 1')
        counts = forward(args.interface_a, args.interface_b, args.delay_ms / 1000, args.loss,
                         args.seed, args.drop_multicast)
        print(json.dumps(counts), flush=True)
    elif args.command == 'check-server':
        check_server(args.port)
    else:
        print(json.dumps(check_client(args.address, args.port, args.count,
                                      args.interval_ms / 1000)), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
