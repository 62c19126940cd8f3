#!/usr/bin/env python3
"""Time per frame of the snake tracker, and how it grows with points and image size.

Synthetic sequences: uniformly coloured discs (each its own hue; the radius follows the
point count, a point every 6 px: see radius_for) moving 2 px a frame on a grey background
with sensor noise; each snake starts inside its disc and is then tracked frame to frame, as
in use. Resampling is off so that the point count stays what the row says. OpenCV, BLAS and
OpenMP are held to one thread: the figures are for one core.

The plan: 1, 3 and 10 snakes of 20, 40, 80 and 160 points at 320×240, 640×480 and
1280×960, every combination whose discs fit the image (side by side on a grid, with room to
move); --quick measures a few rows only.

    source tools/env.sh && python bench/tracker_speed.py [--frames 60] [--quick]

Prints a table and writes bench/out/tracker_speed.json. The headline figure is three
40-point snakes at 640×480 (target: median ≤ 5 ms).
"""

from __future__ import annotations

import os

for _variable in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_variable, '1')  # before numpy is imported: one thread

import argparse  # noqa: E402
from dataclasses import replace  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from grasp_vision_snakes.algorithm.tracker import ObjectSpec, SnakeTracker, TrackerParameters  # noqa: E402

# Ten hues 36° apart (OpenCV hue 0, 18, ..., 162), saturated: neighbouring discs never share
# a colour range (each snake's range is learned inside its initial contour).
COLOURS = [tuple(int(c) for c in cv2.cvtColor(np.uint8([[[hue, 210, 210]]]),
                                               cv2.COLOR_HSV2RGB)[0, 0])
           for hue in (0, 72, 144, 36, 108, 18, 90, 162, 54, 126)]
SPEED = 2.0  # px per frame
SPACING = 6.0  # px between snake points: a disc's radius follows its point count
SNAKES = (1, 3, 10)
POINTS = (20, 40, 80, 160)
SIZES = ((320, 240), (640, 480), (1280, 960))
GAP = 8  # px between discs and from the image border
HEADLINE = (3, 40, 640, 480)


def radius_for(points: int) -> int:
    return max(round(points * SPACING / (2 * np.pi)), 12)


def grid(count: int) -> tuple[int, int]:
    """(columns, rows) of the grid the discs are laid out on."""
    columns = int(np.ceil(np.sqrt(count)))
    return columns, int(np.ceil(count / columns))


def fits(snakes: int, points: int, width: int, height: int, frames: int) -> bool:
    """Do the discs fit side by side, with room to move SPEED px a frame for ``frames``?"""
    radius = radius_for(points)
    columns, rows = grid(snakes)
    travel = SPEED * frames
    return (columns * (2 * radius + GAP) + GAP + travel <= width
            and rows * (2 * radius + GAP) + GAP <= height)


def centres(count: int, radius: int, width: int, height: int) -> list[tuple[float, float]]:
    """Disc centres on a grid over the left part of the image (they move right)."""
    columns, rows = grid(count)
    pitch = 2 * radius + GAP
    xs = GAP + radius + pitch * np.arange(columns)
    ys = np.linspace(radius + GAP, height - radius - GAP, rows) if rows > 1 else [height / 2]
    return [(float(xs[i % columns]), float(ys[i // columns])) for i in range(count)]


NOISE_FIELDS = 5  # distinct noise images per size, cycled (drawing 1280×960×3 is slow)
_noise: dict[tuple[int, int], list[np.ndarray]] = {}


def noise_fields(width: int, height: int, seed: int = 0) -> list[np.ndarray]:
    if (width, height) not in _noise:
        rng = np.random.default_rng(seed)
        _noise[width, height] = [rng.normal(0, 3, (height, width, 3)).astype(np.float32)
                                 for _ in range(NOISE_FIELDS)]
    return _noise[width, height]


def frames(discs: list[tuple[float, float]], radius: int, width: int, height: int, n: int,
           seed: int = 0) -> list[np.ndarray]:
    noise = noise_fields(width, height, seed)
    out = []
    for index in range(n):
        image = np.full((height, width, 3), 110, np.uint8)
        for k, (cx, cy) in enumerate(discs):
            x = cx + SPEED * index
            cv2.circle(image, (int(x * 16), int(cy * 16)), radius * 16, COLOURS[k % 10], -1,
                       cv2.LINE_AA, shift=4)
        out.append(np.clip(image + noise[index % NOISE_FIELDS], 0, 255).astype(np.uint8))
    return out


def measure(snakes: int, points: int, width: int, height: int, n: int
            ) -> tuple[list[float], list[int], list[float], list[float]]:
    """One sequence of ``n`` frames: (seconds per frame, iterations, boundary errors px,
    CPU seconds per frame of this thread: what the frame cost, whatever else ran)."""
    radius = radius_for(points)
    discs = centres(snakes, radius, width, height)
    t = np.linspace(0, 2 * np.pi, points, endpoint=False)
    start = 0.75 * radius
    # The paper's colour model, which the simulator's objects (given by a colour range) are
    # tracked with: a polygon alone would choose the histogram appearance (real scenes,
    # measured by real_video.py), whose surroundings here would be the rest of the disc.
    specs = [
        ObjectSpec(f'disc{k}', polygon=np.column_stack([cx + start * np.cos(t),
                                                        cy + start * np.sin(t)]),
                   appearance='hsv_box')
        for k, (cx, cy) in enumerate(discs)
    ]
    params = replace(TrackerParameters(), resample=False)
    tracker = SnakeTracker(specs, params)
    sequence = frames(discs, radius, width, height, n)
    times, iterations, errors, cpu = [], [], [], []
    for index, image in enumerate(sequence):
        started, started_cpu = time.perf_counter(), time.thread_time()
        results = tracker.process(image)
        elapsed, elapsed_cpu = time.perf_counter() - started, time.thread_time() - started_cpu
        if index < 8:  # the snakes grow from their start inside the discs
            continue
        times.append(elapsed)
        cpu.append(elapsed_cpu)
        iterations.append(max(r.iterations for r in results))
        for (cx, cy), result in zip(discs, results, strict=True):
            if result.polygon is not None:
                d = np.hypot(result.polygon[:, 0] - cx - SPEED * index,
                             result.polygon[:, 1] - cy)
                errors.append(float(np.abs(d - radius).mean()))
    return times, iterations, errors, cpu


def summarise(row: tuple[int, int, int, int], runs: list[tuple[list, ...]]) -> dict:
    """The figures of a row over all its rounds (their frames pooled)."""
    snakes, points, width, height = row
    radius = radius_for(points)
    times = [t for run in runs for t in run[0]]
    iterations = [i for run in runs for i in run[1]]
    errors = [e for run in runs for e in run[2]]
    cpu_ms = np.array([c for run in runs for c in run[3]]) * 1000
    ms = np.array(times) * 1000
    return {
        'snakes': snakes, 'points': points, 'radius_px': radius, 'width': width, 'height': height,
        'median_ms': round(float(np.median(ms)), 3),
        'p95_ms': round(float(np.percentile(ms, 95)), 3),
        'cpu_median_ms': round(float(np.median(cpu_ms)), 3),
        'iterations_mean': round(float(np.mean(iterations)), 2),
        'boundary_px_mean': round(float(np.mean(errors)), 3) if errors else None,
        'frames_timed': len(times),
    }


def run(snakes: int, points: int, width: int, height: int, n: int) -> dict:
    """One row, one round (the figures of a single sequence)."""
    row = (snakes, points, width, height)
    return summarise(row, [measure(*row, n)])


def plan_rows(quick: bool, frames: int) -> list[tuple[int, int, int, int]]:
    """The headline first, then every (snakes, points, width, height) whose discs fit."""
    if quick:
        # The headline, image size at 3 × 40 points, point count at 640×480.
        plan = [HEADLINE, (3, 40, 320, 240), (3, 40, 1280, 960)]
        plan += [(3, points, 640, 480) for points in (20, 80)]
        plan += [(1, 40, 640, 480), (10, 20, 640, 480)]
    else:
        plan = [HEADLINE] + [
            (snakes, points, width, height)
            for width, height in SIZES for snakes in SNAKES for points in POINTS
            if (snakes, points, width, height) != HEADLINE
        ]
    return [row for row in plan if fits(*row, frames)]


def skipped_rows(frames: int) -> list[tuple[int, int, int, int]]:
    return [(snakes, points, width, height)
            for width, height in SIZES for snakes in SNAKES for points in POINTS
            if not fits(snakes, points, width, height, frames)]


def scaling(rows: list[dict]) -> dict:
    """How the cost grows: with the points (linear?), the image area (flat?), the snakes."""
    by_key = {(r['snakes'], r['points'], r['width']): r['median_ms'] for r in rows}
    out: dict = {}
    # Points: for each (snakes, size) with 20 and 160 points, the ratio (linear: <= 8) and a
    # least-squares line t = a + b * points (the share of the 160-point time that is a).
    points_ratio, fixed_share = [], []
    for snakes in SNAKES:
        for width, _ in SIZES:
            series = [(p, by_key[snakes, p, width]) for p in POINTS
                      if (snakes, p, width) in by_key]
            if len(series) >= 3 and series[0][0] == 20:
                x, y = np.array(series, float).T
                slope, intercept = np.polyfit(x, y, 1)
                residual = y - (intercept + slope * x)
                out[f'points_line_{snakes}x_{width}'] = {
                    'ms_fixed': round(float(intercept), 3),
                    'ms_per_point': round(float(slope), 4),
                    'r2': round(float(1 - residual.var() / y.var()), 4) if y.var() > 0 else 1.0,
                    'largest_over_smallest': round(float(y[-1] / y[0]), 2),
                    'points_ratio': round(float(x[-1] / x[0]), 1),
                }
                if series[-1][0] == 160:
                    points_ratio.append(y[-1] / y[0])
                fixed_share.append(intercept / y[-1])
    if points_ratio:
        out['points_160_over_20_max'] = round(float(max(points_ratio)), 2)
    area = [by_key[s, p, 1280] / by_key[s, p, 320] for s in SNAKES for p in POINTS
            if (s, p, 1280) in by_key and (s, p, 320) in by_key]
    if area:
        out['area_1280x960_over_320x240_median'] = round(float(np.median(area)), 2)
        out['area_1280x960_over_320x240_max'] = round(float(max(area)), 2)
    cpu = {(r['snakes'], r['points'], r['width']): r['cpu_median_ms'] for r in rows}
    area_cpu = [cpu[s, p, 1280] / cpu[s, p, 320] for s in SNAKES for p in POINTS
                if (s, p, 1280) in cpu and (s, p, 320) in cpu]
    if area_cpu:
        out['area_1280x960_over_320x240_cpu_median'] = round(float(np.median(area_cpu)), 2)
    points_cpu = [cpu[s, 160, w] / cpu[s, 20, w] for s in SNAKES for w, _ in SIZES
                  if (s, 160, w) in cpu and (s, 20, w) in cpu]
    if points_cpu:
        out['points_160_over_20_cpu_max'] = round(float(max(points_cpu)), 2)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=60)
    parser.add_argument('--quick', action='store_true', help='fewer rows (a smoke run)')
    parser.add_argument('--rounds', type=int, default=3,
                        help='each row is measured this many times, the rows taking turns '
                        '(order reversed every round), and its frames pooled: load on the '
                        'machine hits all rows alike (default 3; --quick: 1)')
    parser.add_argument('--output', type=Path,
                        default=Path(__file__).resolve().parent / 'out' / 'tracker_speed.json')
    args = parser.parse_args()
    cv2.setNumThreads(1)
    rounds = 1 if args.quick else max(args.rounds, 1)
    plan = plan_rows(args.quick, args.frames)
    runs: dict[tuple, list] = {row: [] for row in plan}
    for round_index in range(rounds):
        for row in plan if round_index % 2 == 0 else plan[::-1]:
            runs[row].append(measure(*row, args.frames))
        print(f'round {round_index + 1} of {rounds} done', flush=True)
    rows = [summarise(row, runs[row]) for row in plan]
    print(f'{"snakes":>6} {"points":>6} {"radius":>6} {"image":>9} {"median ms":>10} '
          f'{"p95 ms":>8} {"CPU ms":>7} {"iters":>6} {"boundary px":>12}', flush=True)
    for r in rows:
        print(f'{r["snakes"]:>6} {r["points"]:>6} {r["radius_px"]:>6} '
              f'{r["width"]:>4}x{r["height"]:<4} {r["median_ms"]:>10.2f} {r["p95_ms"]:>8.2f} '
              f'{r["cpu_median_ms"]:>7.2f} {r["iterations_mean"]:>6.1f} '
              f'{r["boundary_px_mean"]:>12.2f}', flush=True)
    print('median, p95: wall time per frame; CPU: median CPU time of the frame (this thread),'
          ' which other jobs on the machine do not inflate')
    print('boundary px: mean distance of the outlines from the circles asked for; OpenCV\'s '
          'anti-aliased cv2.circle draws them about 0.6 px larger (accuracy: compare_peers.py)')
    skipped = [] if args.quick else skipped_rows(args.frames)
    if skipped:
        print('do not fit (discs side by side with room to move): ' + ', '.join(
            f'{s}x{p} at {w}x{h}' for s, p, w, h in skipped))

    def median(snakes, points, width, key='median_ms'):
        return next((r[key] for r in rows
                     if (r['snakes'], r['points'], r['width']) == (snakes, points, width)), None)

    headline = rows[0]
    summary = {'tracker_ms_median': headline['median_ms'], 'tracker_ms_p95': headline['p95_ms'],
               'tracker_cpu_ms_median': headline['cpu_median_ms'],
               'boundary_px_mean': headline['boundary_px_mean'], 'target_ms_median': 5.0}
    ratios = {
        'points_160_over_20': ((3, 160, 1280), (3, 20, 1280)),
        'area_1280x960_over_320x240': ((3, 40, 1280), (3, 40, 320)),
        'snakes_10_over_1': ((10, 40, 1280), (1, 40, 1280)),
    }
    for key, (top, bottom) in ratios.items():
        if median(*top) is not None and median(*bottom) is not None:
            summary[key] = round(median(*top) / median(*bottom), 2)
            summary[f'{key}_cpu'] = round(median(*top, key='cpu_median_ms')
                                          / median(*bottom, key='cpu_median_ms'), 2)
    summary.update(scaling(rows))
    print(f'three 40-point snakes at 640x480: median {headline["median_ms"]:.2f} ms, '
          f'p95 {headline["p95_ms"]:.2f} ms, CPU {headline["cpu_median_ms"]:.2f} ms '
          '(target median <= 5 ms)')
    for key, meaning in (('points_160_over_20', '8x the points (linear: <= 8)'),
                         ('area_1280x960_over_320x240', '16x the image area (flat: ~1)'),
                         ('snakes_10_over_1', '10x the snakes (linear: <= 10)'),
                         ('points_160_over_20_max', '8x the points, worst (snakes, size)'),
                         ('area_1280x960_over_320x240_median',
                          '16x the area, median over (snakes, points)'),
                         ('area_1280x960_over_320x240_max', '16x the area, worst')):
        if key in summary:
            cpu = summary.get(f'{key}_cpu')
            print(f'{key}: {summary[key]}x' + (f' (CPU time: {cpu}x)' if cpu else '')
                  + f'   {meaning}')
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({'summary': summary, 'rows': rows,
                                       'skipped': [list(s) for s in skipped]}, indent=2))
    print(f'wrote {args.output}')


if __name__ == '__main__':
    main()
