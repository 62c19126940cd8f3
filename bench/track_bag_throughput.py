#!/usr/bin/env python3
"""Frames per second of the installed ``track_bag`` (the offline tracker) on bags.

Runs ``track_bag BAG --params FILE --quiet`` as a user would (a subprocess of the installed
executable, no DDS) on the sample bags in ``bags/`` and on a synthetic 640×480 ``rgb8`` bag of
three coloured objects (disc, square, L-shape) moving 4 px a frame, written here with
``grasp_bags.writer.BagWriter``. Reports track_bag's own rate (its summary line:
frames from the first read to the last write, start-up excluded) and the wall-clock rate of
the whole command (Python start-up and imports included), the median of ``--runs`` runs of
each bag (3; the bags take turns), with the spread. OpenCV, BLAS and OpenMP threads 1.

    source tools/env.sh && python bench/track_bag_throughput.py [--frames 150] [--runs 3]
        [--quick]

Prints a table; writes bench/out/track_bag_throughput.json.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import re
import subprocess
import tempfile
import time

import numpy as np

WORKSPACE = Path(__file__).resolve().parents[1]
BAGS = WORKSPACE / 'bags'
OUT = Path(__file__).resolve().parent / 'out'
SAMPLE_BAGS = [  # (bag, parameter file, what it holds)
    ('touch', 'touch_tracker.yaml', '320x240 rgb8 Image, 2 objects'),
    ('grasp_extract', 'grasp_extract_tracker.yaml', '640x480 JPEG CompressedImage, 3 objects'),
]
SUMMARY = re.compile(r'track_bag: (\d+) frames of (\S+) in ([\d.]+) s \(([\d.]+) frames/s\), '
                     r'(\d+) skipped')
SYNTHETIC_PARAMS = """\
snake_tracker:
  ros__parameters:
    objects: [disc, square, ell]
    disc: {color_range: [170, 90, 60, 10, 255, 255]}     # red
    square: {color_range: [55, 90, 60, 75, 255, 255]}   # green
    ell: {color_range: [102, 90, 60, 122, 255, 255]}    # blue
"""


def track_bag_executable() -> Path:
    from grasp_testing.processes import installed_executable

    return installed_executable('grasp_vision_snakes', 'track_bag')


def write_synthetic_bag(path: Path, frames: int, width: int = 640, height: int = 480,
                        rate: float = 30.0) -> None:
    """Three uniformly coloured objects moving 4 px a frame to and fro, noise sigma 4, rgb8."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Image

    from grasp_bags.writer import BagWriter
    from grasp_testing import synthetic_images as synthetic

    rng = np.random.default_rng(0)
    noise = [rng.normal(0.0, 4.0, (height, width, 3)) for _ in range(5)]
    span = max(width - 160.0, 1.0)  # from x = 80 to the right and back (a triangle wave)
    with BagWriter(path) as bag:
        for index in range(frames):
            along = (4.0 * index) % (2 * span)
            x = 80.0 + (along if along <= span else 2 * span - along)
            outlines = [
                (synthetic.disc_outline((x, 0.2 * height), 45), (200, 40, 40)),
                (synthetic.square_outline((x, 0.5 * height), 90), (40, 170, 60)),
                (synthetic.l_shape_outline((x - 55, 0.8 * height - 55), 110, 40),
                 (40, 80, 200)),
            ]
            image = np.zeros((height, width, 3))
            covered = np.zeros((height, width))
            for outline, colour in outlines:
                share = synthetic.coverage(outline, (height, width))
                image += share[..., None] * np.asarray(colour, float)
                covered += share
            image += (1.0 - covered)[..., None] * np.asarray(synthetic.BACKGROUND, float)
            pixels = np.clip(np.rint(image + noise[index % len(noise)]), 0, 255).astype(np.uint8)
            stamp_ns = 1_700_000_000 * 10**9 + round(index * 1e9 / rate)
            message = Image(height=height, width=width, encoding='rgb8', step=width * 3)
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, 10**9)
            message.header.frame_id = 'camera_optical_frame'
            message.data = pixels.tobytes()
            bag.write('/camera/image_raw', 'sensor_msgs/msg/Image', stamp_ns,
                      serialize_message(message))


def run_track_bag(bag: Path, params: Path, output: Path, env: dict) -> dict:
    command = [str(track_bag_executable()), str(bag), '--params', str(params),
               '--output', str(output), '--overwrite', '--quiet']
    started = time.perf_counter()
    result = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    wall = time.perf_counter() - started
    match = SUMMARY.search(result.stdout)
    if result.returncode != 0 or match is None:
        raise SystemExit(f'track_bag failed on {bag} (exit {result.returncode}):\n'
                         f'{result.stdout[-1500:]}\n{result.stderr[-1500:]}')
    frames = int(match.group(1))
    levels = re.findall(r'^\s+(\S+): tracking (\d+), degraded (\d+), lost (\d+)$',
                        result.stdout, re.MULTILINE)
    return {
        'frames': frames,
        'topic': match.group(2),
        'seconds': float(match.group(3)),
        'frames_per_s': float(match.group(4)),
        'skipped': int(match.group(5)),
        'wall_s': round(wall, 2),
        'wall_frames_per_s': round(frames / wall, 1),
        'objects': {name: {'tracking': int(ok), 'degraded': int(warn), 'lost': int(lost)}
                    for name, ok, warn, lost in levels},
    }


def median_run(label: str, what: str, results: list[dict]) -> dict:
    """The run of median track_bag rate (its figures), with the spread of the rates."""
    rates = [r['frames_per_s'] for r in results]
    middle = sorted(results, key=lambda r: r['frames_per_s'])[len(results) // 2]
    return {'bag': label, 'content': what, **middle, 'runs': len(results),
            'frames_per_s_min': min(rates), 'frames_per_s_max': max(rates)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=150, help='frames of the synthetic bag')
    parser.add_argument('--quick', action='store_true', help='a 60-frame synthetic bag, 1 run')
    parser.add_argument('--runs', type=int, default=3,
                        help='runs of each bag, taking turns; the median is reported (default '
                        '3: the bags are short, one run varies by a third on a shared machine)')
    parser.add_argument('--output', type=Path, default=OUT / 'track_bag_throughput.json')
    args = parser.parse_args()
    if args.quick:
        args.frames, args.runs = min(args.frames, 60), 1
    if args.runs < 1:
        parser.error('--runs must be at least 1')
    env = {**os.environ, 'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1',
           'MKL_NUM_THREADS': '1', 'OPENCV_FOR_THREADS_NUM': '1'}
    with tempfile.TemporaryDirectory(prefix='bench-track-bag-') as scratch:
        scratch = Path(scratch)
        cases = [(f'bags/{name}', what, BAGS / name, BAGS / params)
                 for name, params, what in SAMPLE_BAGS]
        synthetic_bag = scratch / 'synthetic'
        write_synthetic_bag(synthetic_bag, args.frames)
        params = scratch / 'synthetic_tracker.yaml'
        params.write_text(SYNTHETIC_PARAMS)
        cases.append((f'synthetic ({args.frames} frames)', '640x480 rgb8 Image, 3 objects',
                      synthetic_bag, params))
        runs: list[list[dict]] = [[] for _ in cases]
        for _ in range(args.runs):  # the bags take turns: load drifts hit all alike
            for index, (_, _, bag, params) in enumerate(cases):
                runs[index].append(run_track_bag(bag, params, scratch / 'out', env))
    rows = [median_run(label, what, results)
            for (label, what, _, _), results in zip(cases, runs, strict=True)]
    print(f'{"bag":<26} {"content":<40} {"frames":>6} {"frames/s":>9} {"(min-max)":>13} '
          f'{"wall frames/s":>13} {"lost":>5}')
    for r in rows:
        lost = sum(o['lost'] for o in r['objects'].values())
        spread = f'{r["frames_per_s_min"]:.0f}-{r["frames_per_s_max"]:.0f}'
        print(f'{r["bag"]:<26} {r["content"]:<40} {r["frames"]:>6} {r["frames_per_s"]:>9.1f} '
              f'{spread:>13} {r["wall_frames_per_s"]:>13.1f} {lost:>5}')
    print(f'median of {args.runs} run(s) of each bag')
    summary = {f'track_bag_fps_{Path(r["bag"].split()[0]).name}': r['frames_per_s'] for r in rows}
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({'summary': summary, 'rows': rows}, indent=2))
    print(f'wrote {args.output}')


if __name__ == '__main__':
    main()
