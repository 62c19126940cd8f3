#!/usr/bin/env python3
"""The graph split over two hosts: grasp + extraction across a network link (issue 18).

Two network namespaces of this machine are the hosts: "robot" (fake valve board on a pty,
the driver on the serial backend, the simulated camera) and "workstation" (snake tracker,
contact monitor, supervisor), joined by a veth pair; every byte between them crosses it
(UDP only: the shared-memory transport is left out of the multi-host profile, since the
namespaces share /dev/shm). See grasp_bringup.two_hosts and docs/deployment.md. Needs root
and iproute2 (it says why and exits 2 otherwise); whatever it makes is removed at the end,
also on a failure or Ctrl-C.

Each run is the grasp_extract scenario to its end; measured on the robot side:

- ``fps``, ``dropped``: frames the tracker processed per second, and camera frames it never
  processed (the demo report's definitions); ``frames``: processed / made;
- ``latency``: image stamp (the camera, robot) to the receipt of the first valve command of
  that frame (robot): median and p95, ms; both on the robot's clock;
- ``image age``: image stamp to its arrival at the tracker (workstation), median, ms (the
  tracker's own figure: one clock here; on two hosts it needs them in step); ``contacts``:
  image stamp to the receipt of its ``/contacts`` back on the robot (the loop without the
  supervisor), median, ms;
- ``MB/s``: bytes robot → workstation over the link (veth counters / duration) and the image
  bytes of the processed frames / duration;
- with ``cut``: the link is taken down 2 s into grasp for 3 s: the time until the measured
  pressures are all zero (bound: command_timeout + 0.5 s = 1.5 s), the largest pressure after
  the link is back and before the new start, the queued commands the driver ignored (stale),
  and the new start's run to its end.

Runs: ``compressed`` and ``raw`` (image_transport of the tracker) on the plain veth;
``compressed-lossy`` and ``raw-lossy`` with ``--delay-ms`` (2) and ``--loss`` (1 %) each way
through the user-space link emulator (these kernels have no netem; the emulator is checked
first with a UDP echo: round trip and loss); ``cut`` (compressed); ``localhost``: raw frames
with discovery LOCALHOST + ROS_STATIC_PEERS instead of SUBNET + ROS_STATIC_PEERS (the link
carries every frame twice: why the deployment uses SUBNET); ``shm``: raw frames with the
shipped multi-host profile, shared memory on, between the namespaces; ``raw-default-buffers``:
raw frames with the system's socket buffers instead of the profile's 4 MB; ``no-multicast``:
compressed through the emulator dropping every multicast frame (no delay, no loss): discovery
by the static peers alone; ``compressed-lossy-frag30``: as compressed-lossy, but with the
kernel's ``net.ipv4.ipfrag_time`` of 30 s instead of the 2 s the bed sets (docs/deployment.md).

    sudo -E bash -c 'source tools/env.sh && python bench/two_hosts.py [--runs compressed raw
        compressed-lossy cut] [--repeat 2] [--delay-ms 2] [--loss 0.01] [--domain-id 150]'

Prints a table per repetition; writes bench/out/two_hosts.json, each run's logs in
bench/out/two_hosts/<run>-<n>/logs/.
"""

from __future__ import annotations

import argparse
from datetime import UTC, datetime
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys
import time
from typing import Any

from grasp_bringup.reporting.machine_load import load_average
from grasp_bringup.two_hosts import netns
from grasp_bringup.two_hosts.bed import BedOptions, Cut, run

OUT = Path(__file__).resolve().parent / 'out'
DEFAULT_RUNS = ('compressed', 'raw', 'compressed-lossy', 'cut')
ALL_RUNS = ('compressed', 'raw', 'compressed-lossy', 'raw-lossy', 'cut', 'localhost', 'shm',
            'raw-default-buffers', 'no-multicast', 'compressed-lossy-frag30')


def options_of(name: str, args: argparse.Namespace) -> BedOptions:
    emulation = netns.LinkEmulation(args.delay_ms, args.loss, seed=args.seed)
    common: dict[str, Any] = {'domain_id': args.domain_id, 'timeout_s': args.timeout}
    if args.jpeg_quality is not None:
        common['overrides'] = {'camera': {'jpeg_quality': args.jpeg_quality}}
    if args.ipfrag_time is not None:
        common['sysctls'] = {'net.ipv4.ipfrag_time': str(args.ipfrag_time)}  # default: 2 s
    if args.max_message is not None:
        common['udp_max_message'] = args.max_message
    return {
        'compressed': BedOptions(**common),
        'raw': BedOptions(image_transport='raw', **common),
        'compressed-lossy': BedOptions(emulation=emulation, **common),
        'raw-lossy': BedOptions(image_transport='raw', emulation=emulation, **common),
        'cut': BedOptions(cut=Cut(phase='grasp', after_s=2.0, for_s=3.0, settle_s=5.0),
                          **common),
        'localhost': BedOptions(image_transport='raw', discovery='localhost', **common),
        'shm': BedOptions(image_transport='raw', profile='multi_host', **common),
        'raw-default-buffers': BedOptions(image_transport='raw', profile='udp_default_buffers',
                                          **common),
        'no-multicast': BedOptions(emulation=netns.LinkEmulation(drop_multicast=True), **common),
        'compressed-lossy-frag30': BedOptions(emulation=emulation, **{
            **common, 'sysctls': {'net.ipv4.ipfrag_time': '30'}}),
    }[name]


def check_link(emulation: netns.LinkEmulation | None, out_dir: Path) -> dict[str, Any]:
    """Round trip and loss of 2000 UDP echoes over the link (through the emulator)."""
    with netns.TwoHosts(emulation, log_dir=out_dir) as bed:
        server = subprocess.Popen(bed.workstation.command(
            [sys.executable, '-m', 'grasp_bringup.two_hosts.link_emulator', 'check-server']),
            stdout=subprocess.PIPE, text=True, start_new_session=True)
        try:
            server.stdout.readline()
            out = subprocess.run(bed.robot.command(
                [sys.executable, '-m', 'grasp_bringup.two_hosts.link_emulator', 'check-client',
                 bed.workstation.address, '--count', '2000']), capture_output=True, text=True,
                timeout=60, check=True)
        finally:
            server.terminate()
            server.wait(timeout=5)
        return json.loads(out.stdout)


def row(name: str, result: dict[str, Any]) -> dict[str, Any]:
    """The figures of one run, flat."""
    probe = result.get('probe') or {}
    figures = probe.get('figures') or {}
    link = probe.get('link') or {}
    seconds = link.get('seconds') or 0
    latency = figures.get('latency_ms') or {}
    cut = probe.get('cut') or {}
    counters = result.get('counters', {}).get('robot', {})
    return {
        'run': name,
        'result': probe.get('phase') or f'probe exit {probe.get("exit")}',
        'fps': figures.get('fps'),
        'dropped': figures.get('dropped_frames'),
        'frames': f'{figures.get("frames_processed")}/{figures.get("camera_frames")}',
        'latency_median_ms': latency.get('median'),
        'latency_p95_ms': latency.get('p95'),
        'contacts_ms': (figures.get('contacts_latency_ms') or {}).get('median'),
        'image_age_ms': (probe.get('tracker') or {}).get('image_age_ms_median'),
        'link_mb_s': link.get('robot_to_workstation_mb_s'),
        'images_mb_s': (round(probe.get('image_bytes_processed', 0) / seconds / 1e6, 3)
                        if seconds else None),
        'link_per_image_byte': (round(link['robot_to_workstation_bytes']
                                      / probe['image_bytes_processed'], 3)
                                if probe.get('image_bytes_processed') else None),
        'jpeg_kb': (round(probe['jpeg_bytes_median'] / 1000, 1)
                    if probe.get('jpeg_bytes_median') else None),
        'vent_s': cut.get('vent_s'),
        'stale_ignored': cut.get('stale_commands_after_link_up'),
        'max_pa_after_link_up': cut.get('max_pa_after_link_up'),
        'restart': (probe.get('restart') or {}).get('ok'),
        'veth_tx_mb_total': round(counters.get('tx_bytes', 0) / 1e6, 1),
        'emulator': result.get('emulator'),
        'load': result.get('load'),
    }


COLUMNS = (('run', '{}'), ('result', '{}'), ('fps', '{}'), ('dropped', '{}'),
           ('frames', '{}'), ('latency_median_ms', '{}'), ('latency_p95_ms', '{}'),
           ('contacts_ms', '{}'), ('image_age_ms', '{}'), ('link_mb_s', '{}'),
           ('images_mb_s', '{}'),
           ('link_per_image_byte', '{}'), ('vent_s', '{}'), ('stale_ignored', '{}'),
           ('max_pa_after_link_up', '{}'), ('restart', '{}'))


def table(rows: list[dict[str, Any]]) -> str:
    header = '| ' + ' | '.join(name for name, _ in COLUMNS) + ' | load 1 min |'
    lines = [header, '|' + '---|' * (len(COLUMNS) + 1)]
    for r in rows:
        cells = ['' if r.get(name) is None else form.format(r[name]) for name, form in COLUMNS]
        load = r.get('load') or {}
        cells.append(f'{load.get("start", ["?"])[0]} → {load.get("end", ["?"])[0]}')
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', nargs='+', default=list(DEFAULT_RUNS), choices=ALL_RUNS)
    parser.add_argument('--repeat', type=int, default=1)
    parser.add_argument('--delay-ms', type=float, default=2.0)
    parser.add_argument('--loss', type=float, default=0.01)
    parser.add_argument('--seed', type=int, default=1, help="the emulator's loss seed")
    parser.add_argument('--domain-id', type=int, default=150)
    parser.add_argument('--timeout', type=float, default=90.0)
    parser.add_argument('--ipfrag-time', type=int, default=None,
                        help='net.ipv4.ipfrag_time in both namespaces (the kernel: 30 s)')
    parser.add_argument('--max-message', type=int, default=None,
                        help="the UDP transport's maxMessageSize (Fast DDS: 65500 bytes)")
    parser.add_argument('--jpeg-quality', type=int, default=None,
                        help="the camera's jpeg_quality (default: its configuration's, 90)")
    args = parser.parse_args(argv)
    reason = netns.unavailable()
    if reason:
        print(f'two_hosts: cannot make the two hosts here: {reason}', file=sys.stderr)
        return 2
    out_root = OUT / 'two_hosts'
    shutil.rmtree(out_root, ignore_errors=True)
    report: dict[str, Any] = {'started': datetime.now(UTC).isoformat(timespec='seconds'),
                              'cpus': os.cpu_count(), 'runs': [], 'link_check': None,
                              'delay_ms': args.delay_ms, 'loss': args.loss}
    if any(name.endswith('-lossy') for name in args.runs):
        emulation = netns.LinkEmulation(args.delay_ms, args.loss, seed=args.seed)
        report['link_check'] = {'emulated': check_link(emulation, out_root / 'check'),
                                'plain': check_link(None, out_root / 'check')}
        print(f'link check, {emulation.describe()}: {json.dumps(report["link_check"])}',
              flush=True)
    status = 0
    try:
        for repetition in range(1, args.repeat + 1):
            rows = []
            for name in args.runs:
                options = options_of(name, args)
                start_load = load_average()
                started = time.monotonic()
                try:
                    result = run(options, out_root / f'{name}-{repetition}')
                except Exception as error:  # one failed run: say why, go on with the others
                    result = {'error': f'{type(error).__name__}: {error}'}
                    status = 1
                result['load'] = {'start': start_load, 'end': load_average()}
                result['seconds'] = round(time.monotonic() - started, 1)
                figures = row(name, result)
                if (result.get('probe') or {}).get('phase') != 'done':
                    status = 1
                rows.append(figures)
                report['runs'].append({'name': name, 'repetition': repetition,
                                       'figures': figures, 'result': result})
                print(f'{name} #{repetition}: {figures["result"]}, {result["seconds"]} s'
                      + (f' ({result["error"]})' if 'error' in result else ''), flush=True)
            print(f'\nrepetition {repetition} ({os.cpu_count()} CPUs):\n{table(rows)}\n',
                  flush=True)
    finally:
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / 'two_hosts.json').write_text(json.dumps(report, indent=1, default=str) + '\n')
        left = [n for n in netns.namespaces() if n.startswith(netns.NETNS_PREFIX)]
        if left:
            print(f'two_hosts: namespaces left: {left}', file=sys.stderr)
            status = 1
    return status


if __name__ == '__main__':
    sys.exit(main())
