#!/usr/bin/env python3
"""Time per frame of the snake tracker, and how it grows with points and image size.

Synthetic sequences: uniformly coloured discs (radius 40 px, each its own hue) moving 2 px a
frame on a grey background with sensor noise; each snake starts inside its disc and is then
tracked frame to frame, as in use. Resampling is off so that the point count stays what the
row says. OpenCV is held to one thread: the figures are for one core.

    source tools/env.sh && python bench/tracker_speed.py [--frames 60] [--quick]

Prints a table and writes bench/out/tracker_speed.json. The headline figure is three
40-point snakes at 640×480 (target: median ≤ 5 ms).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import json
from pathlib import Path
import time

import cv2
import numpy as np

from grasp_vision_snakes.tracker import ObjectSpec, SnakeTracker, TrackerParameters

COLOURS = [(200, 40, 40), (40, 180, 60), (40, 70, 210), (210, 190, 40), (170, 40, 190),
           (40, 190, 190), (230, 120, 30), (120, 60, 20), (90, 200, 120), (200, 90, 150)]
SPEED = 2.0  # px per frame
SPACING = 6.0  # px between snake points: a disc's radius follows its point count


def radius_for(points: int) -> int:
    return max(round(points * SPACING / (2 * np.pi)), 12)


def centres(count: int, radius: int, width: int, height: int) -> list[tuple[float, float]]:
    """Disc centres on a grid over the left part of the image (they move right)."""
    columns = int(np.ceil(np.sqrt(count)))
    rows = int(np.ceil(count / columns))
    xs = np.linspace(radius + 10, max(width * 0.6, radius + 20), columns)
    ys = np.linspace(radius + 10, height - radius - 10, rows) if rows > 1 else [height / 2]
    return [(float(xs[i % columns]), float(ys[i // columns])) for i in range(count)]


def frames(discs: list[tuple[float, float]], radius: int, width: int, height: int, n: int,
           seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for index in range(n):
        image = np.full((height, width, 3), 110, np.uint8)
        for k, (cx, cy) in enumerate(discs):
            x = cx + SPEED * index
            cv2.circle(image, (int(x * 16), int(cy * 16)), radius * 16, COLOURS[k % 10], -1,
                       cv2.LINE_AA, shift=4)
        noise = rng.normal(0, 3, image.shape)
        out.append(np.clip(image + noise, 0, 255).astype(np.uint8))
    return out


def run(snakes: int, points: int, width: int, height: int, n: int) -> dict:
    radius = radius_for(points)
    discs = centres(snakes, radius, width, height)
    t = np.linspace(0, 2 * np.pi, points, endpoint=False)
    start = 0.75 * radius
    specs = [
        ObjectSpec(f'disc{k}', polygon=np.column_stack([cx + start * np.cos(t),
                                                        cy + start * np.sin(t)]))
        for k, (cx, cy) in enumerate(discs)
    ]
    params = replace(TrackerParameters(), resample=False)
    tracker = SnakeTracker(specs, params)
    sequence = frames(discs, radius, width, height, n)
    times, iterations, errors = [], [], []
    for index, image in enumerate(sequence):
        started = time.perf_counter()
        results = tracker.process(image)
        elapsed = time.perf_counter() - started
        if index < 8:  # the snakes grow from their start inside the discs
            continue
        times.append(elapsed)
        iterations.append(max(r.iterations for r in results))
        for (cx, cy), result in zip(discs, results, strict=True):
            if result.polygon is not None:
                d = np.hypot(result.polygon[:, 0] - cx - SPEED * index,
                             result.polygon[:, 1] - cy)
                errors.append(float(np.abs(d - radius).mean()))
    ms = np.array(times) * 1000
    return {
        'snakes': snakes, 'points': points, 'radius_px': radius, 'width': width, 'height': height,
        'median_ms': round(float(np.median(ms)), 3),
        'p95_ms': round(float(np.percentile(ms, 95)), 3),
        'iterations_mean': round(float(np.mean(iterations)), 2),
        'boundary_px_mean': round(float(np.mean(errors)), 3) if errors else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=60)
    parser.add_argument('--quick', action='store_true', help='fewer rows (a smoke run)')
    parser.add_argument('--output', type=Path,
                        default=Path(__file__).resolve().parent / 'out' / 'tracker_speed.json')
    args = parser.parse_args()
    cv2.setNumThreads(1)
    # Headline, then: image size at three 40-point snakes; point count (and so object size:
    # a point every 6 px) at 1280x960; number of snakes at 1280x960.
    plan = [(3, 40, 640, 480)]
    if not args.quick:
        plan += [(3, 40, 320, 240), (3, 40, 1280, 960)]
        plan += [(3, points, 1280, 960) for points in (20, 80, 160)]
        plan += [(1, 40, 1280, 960), (10, 40, 1280, 960)]
    rows = [run(*row, args.frames) for row in plan]
    print(f'{"snakes":>6} {"points":>6} {"radius":>6} {"image":>9} {"median ms":>10} '
          f'{"p95 ms":>8} {"iters":>6} {"boundary px":>12}')
    for r in rows:
        print(f'{r["snakes"]:>6} {r["points"]:>6} {r["radius_px"]:>6} '
              f'{r["width"]:>4}x{r["height"]:<4} {r["median_ms"]:>10.2f} {r["p95_ms"]:>8.2f} '
              f'{r["iterations_mean"]:>6.1f} {r["boundary_px_mean"]:>12.2f}')

    def median(snakes, points, width):
        return next(r['median_ms'] for r in rows
                    if (r['snakes'], r['points'], r['width']) == (snakes, points, width))

    headline = rows[0]
    summary = {'tracker_ms_median': headline['median_ms'], 'tracker_ms_p95': headline['p95_ms'],
               'boundary_px_mean': headline['boundary_px_mean'], 'target_ms_median': 5.0}
    if not args.quick:
        summary['points_160_over_20'] = round(median(3, 160, 1280) / median(3, 20, 1280), 2)
        summary['area_1280x960_over_320x240'] = round(median(3, 40, 1280) / median(3, 40, 320), 2)
        summary['snakes_10_over_1'] = round(median(10, 40, 1280) / median(1, 40, 1280), 2)
    print(f'three 40-point snakes at 640x480: median {headline["median_ms"]:.2f} ms, '
          f'p95 {headline["p95_ms"]:.2f} ms (target median <= 5 ms)')
    for key, meaning in (('points_160_over_20', '8x the points (linear: <= 8)'),
                         ('area_1280x960_over_320x240', '16x the image area (flat: ~1)'),
                         ('snakes_10_over_1', '10x the snakes (linear: <= 10)')):
        if key in summary:
            print(f'{key}: {summary[key]}x   {meaning}')
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({'summary': summary, 'rows': rows}, indent=2))
    print(f'wrote {args.output}')


if __name__ == '__main__':
    main()
