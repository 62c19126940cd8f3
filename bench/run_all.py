#!/usr/bin/env python3
"""Every benchmark of the workspace, one after the other: what ``make bench`` runs.

1. ``tracker_speed.py``: tracker time per frame, 1/3/10 snakes × 20/40/80/160 points ×
   320×240/640×480/1280×960;
   ``greedy_kernel.py``: the greedy fit compiled (numba) against the numpy reference, per
   frame, on grasp_extract's frames (1 and 3 objects);
2. ``compare_peers.py``: against scikit-image's active contour and the plain-loop snake, time
   and accuracy on the same synthetic sequences;
3. ``track_bag_throughput.py``: frames per second of the installed ``track_bag``;
4. ``dds_frames.py``: 640×480 frames between two processes, with and without the workspace's
   Fast DDS profile;
5. ``live_loop.py``: the running graph at 30 and 60 Hz, frames sustained and latency from
   image stamp to valve command;
6. ``real_video.py``, with ``--real-video DIR`` (a folder in the DAVIS layout: not shipped,
   its licence is not ours): J and F per real sequence against the baselines, and
   ``track_bag`` on a bag of each.

Each runs in its own interpreter with one thread for OpenCV, BLAS and OpenMP; its output is
shown and kept in bench/out/<name>.log, its figures in bench/out/<name>.json. Then
bench/results.json gets the headline figures of this run (and every step's summary), and
bench/out/scaling.png the tracker's time against points and image area.

    source tools/env.sh && python bench/run_all.py [--quick] [--skip live_loop ...]
        [--real-video DIR]        (make bench REAL_VIDEO=DIR)

--quick: fewer frames and rows everywhere (about 1.5 minutes); the full run
takes about four on the 2-core build machine.
Exit status 1 when a step failed (the others still run; its figures are null).
"""

from __future__ import annotations

import argparse
from datetime import UTC, datetime
import json
import os
from pathlib import Path
import platform
import random
import subprocess
import sys
import time

BENCH = Path(__file__).resolve().parent
OUT = BENCH / 'out'
RESULTS = BENCH / 'results.json'
TARGETS = {
    'tracker_ms_median': '< 5 ms (three 40-point snakes, 640x480)',
    'speedup_vs_plain_loop': '>= 20x',
    'speedup_vs_skimage': '>= 10x at equal or better accuracy',
    'loop_hz_sustained': '60 Hz',
    'tracker_scaling': 'linear in points, nearly flat in image area',
}


def steps(quick: bool, real_video: Path | None = None) -> list[tuple[str, list[str]]]:
    """(name, arguments) of each benchmark script, in the order they run."""
    domain = str(random.randint(150, 200))
    videos = [('real_video', ['--data', str(real_video), '--track-bag',
                              '--json', str(OUT / 'real_video.json')])] if real_video else []
    return [
        ('tracker_speed', ['--quick'] if quick else []),
        ('greedy_kernel', ['--quick'] if quick else []),
        ('compare_peers', ['--quick'] if quick else []),
        ('track_bag_throughput', ['--quick'] if quick else []),
        ('dds_frames', ['--frames', '60' if quick else '150']),
        ('live_loop', ['--duration', '4' if quick else '10', '--domain-id', domain]),
        *videos,
    ]


def run_step(name: str, arguments: list[str], env: dict) -> tuple[bool, float]:
    """Run bench/<name>.py, echoing its output and keeping it in out/<name>.log."""
    command = [sys.executable, str(BENCH / f'{name}.py'), *arguments]
    print(f'\n=== {name}: {" ".join(Path(c).name if i == 1 else c for i, c in enumerate(command))}',
          flush=True)
    started = time.monotonic()
    OUT.mkdir(parents=True, exist_ok=True)
    with open(OUT / f'{name}.log', 'w') as log:
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   text=True, env=env, cwd=BENCH.parent)
        try:
            for line in process.stdout:
                sys.stdout.write(line)
                sys.stdout.flush()
                log.write(line)
            process.wait()
        finally:
            if process.poll() is None:  # interrupted: its own clean-up stops what it started
                process.terminate()
                process.wait(timeout=30)
    elapsed = time.monotonic() - started
    print(f'=== {name}: exit {process.returncode} after {elapsed:.0f} s', flush=True)
    return process.returncode == 0, elapsed


def load_summary(name: str) -> dict | None:
    """The 'summary' of out/<name>.json (dds_frames: its last printed line)."""
    if name == 'dds_frames':
        lines = (OUT / 'dds_frames.log').read_text().strip().splitlines()
        try:
            return json.loads(lines[-1]) if lines else None
        except json.JSONDecodeError:
            return None
    path = OUT / f'{name}.json'
    if not path.is_file():
        return None
    return json.loads(path.read_text()).get('summary')


def headline(summaries: dict) -> dict:
    """The figures the issue asks for, null with a note where a step did not deliver."""
    tracker = summaries.get('tracker_speed') or {}
    kernel = summaries.get('greedy_kernel') or {}
    peers = summaries.get('compare_peers') or {}
    loop = summaries.get('live_loop') or {}
    figures = {
        'tracker_ms_median': tracker.get('tracker_ms_median'),
        'tracker_ms_p95': tracker.get('tracker_ms_p95'),
        'fit_speedup_numba_three_objects': kernel.get('fit_speedup_numba_three_objects'),
        'frame_speedup_numba_three_objects': kernel.get('frame_speedup_numba_three_objects'),
        'speedup_vs_skimage': peers.get('speedup_vs_skimage'),
        'speedup_vs_skimage_roi': peers.get('speedup_vs_skimage_roi'),
        'speedup_vs_plain_loop': peers.get('speedup_vs_plain_loop'),
        'speedup_vs_plain_loop_no_prediction': peers.get('speedup_vs_plain_loop_no_prediction'),
        'speedup_vs_skimage_three_objects': peers.get('speedup_vs_skimage_three_objects'),
        'speedup_vs_plain_loop_three_objects': peers.get('speedup_vs_plain_loop_three_objects'),
        'iou_ours': peers.get('iou_ours'),
        'iou_skimage': peers.get('iou_skimage'),
        'iou_plain_loop': peers.get('iou_plain_loop'),
        'boundary_px_ours': peers.get('boundary_px_ours'),
        'boundary_px_skimage': peers.get('boundary_px_skimage'),
        'loop_hz_sustained': loop.get('loop_hz_sustained'),
        'latency_ms_median': loop.get('latency_ms_median'),
        'latency_ms_p95': loop.get('latency_ms_p95'),
        'loop_camera_limited_at': loop.get('loop_camera_limited_at'),
        'vision_hz_sustained_replay': loop.get('vision_hz_sustained_replay'),
        'points_160_over_20': tracker.get('points_160_over_20'),
        'area_1280x960_over_320x240': tracker.get('area_1280x960_over_320x240'),
    }
    video = summaries.get('real_video') or {}
    for key in ('tracker_mean_J', 'tracker_mean_F', 'still_mean_J', 'hsv_box_mean_J',
                'skimage_mean_J', 'tracker_ms_median', 'tracker_ms_p95', 'tracker_below_still',
                'track_bag_within_budget', 'sequences'):
        if key in video:
            figures[f'real_video_{key}'] = video[key]
    notes = {}
    for key, step in (('tracker_ms_median', 'tracker_speed'),
                      ('speedup_vs_skimage', 'compare_peers'),
                      ('loop_hz_sustained', 'live_loop'),
                      ('latency_ms_median', 'live_loop')):
        if figures[key] is not None:
            continue
        if not summaries.get(step):
            notes[key] = f'{step} did not run or failed: see bench/out/{step}.log'
        elif key == 'loop_hz_sustained':
            notes[key] = loop.get('loop_hz_sustained_note', '')
    if loop:
        for key, value in loop.items():
            if key.startswith(('loop_', 'vision_replay_')) and '_at_' in key:
                figures[key] = value
    return {**figures, 'notes': notes}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer frames and rows')
    parser.add_argument('--skip', nargs='*', default=[], metavar='STEP',
                        help='steps to leave out (tracker_speed, greedy_kernel, compare_peers, '
                        'track_bag_throughput, dds_frames, live_loop, real_video)')
    parser.add_argument('--real-video', type=Path, metavar='DIR',
                        help='also run real_video.py on this folder (DAVIS layout)')
    args = parser.parse_args()
    if args.real_video is not None and not args.real_video.is_dir():
        parser.error(f'--real-video {args.real_video}: not a folder')
    env = {**os.environ, 'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1',
           'MKL_NUM_THREADS': '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    load_before = os.getloadavg()
    started = time.monotonic()
    summaries, timings, failed = {}, {}, []
    for name, arguments in steps(args.quick, args.real_video):
        if name in args.skip:
            continue
        ok, timings[name] = run_step(name, arguments, env)
        summaries[name] = load_summary(name) if ok else None
        if not ok:
            failed.append(name)
    plot = None
    if summaries.get('tracker_speed'):
        from scaling_plot import draw_scaling

        plot = draw_scaling(OUT / 'tracker_speed.json', OUT / 'scaling.png')
        print(f'\nplot: {plot}')
    results = {
        'generated': datetime.now(UTC).isoformat(timespec='seconds'),
        'mode': 'quick' if args.quick else 'full',
        'machine': {
            'cpus': os.cpu_count(),
            'load_average_before': [round(v, 2) for v in load_before],
            'load_average_after': [round(v, 2) for v in os.getloadavg()],
            'python': platform.python_version(),
            **versions(),
        },
        **headline(summaries),
        'targets': TARGETS,
        'failed_steps': failed,
        'seconds': {name: round(t) for name, t in timings.items()},
        'plot': str(plot.relative_to(BENCH.parent)) if plot else None,
        'steps': summaries,
    }
    RESULTS.write_text(json.dumps(results, indent=2) + '\n')
    print(f'\nheadline figures ({results["mode"]} run, '
          f'{time.monotonic() - started:.0f} s):')
    for key in ('tracker_ms_median', 'fit_speedup_numba_three_objects',
                'frame_speedup_numba_three_objects', 'speedup_vs_skimage',
                'speedup_vs_skimage_roi',
                'speedup_vs_plain_loop', 'speedup_vs_plain_loop_no_prediction',
                'speedup_vs_skimage_three_objects', 'speedup_vs_plain_loop_three_objects',
                'iou_ours', 'iou_skimage', 'iou_plain_loop', 'loop_hz_sustained',
                'latency_ms_median', 'vision_hz_sustained_replay',
                *(k for k in results if k.startswith('real_video_'))):
        print(f'  {key}: {results[key]}')
    for key, note in results['notes'].items():
        print(f'  note on {key}: {note}')
    print(f'wrote {RESULTS}')
    if failed:
        print(f'failed: {", ".join(failed)}', file=sys.stderr)
    return 1 if failed else 0


def versions() -> dict:
    found = {}
    for module in ('numpy', 'cv2', 'skimage'):
        try:
            found[module] = __import__(module).__version__
        except ImportError:
            found[module] = None
    return found


if __name__ == '__main__':
    sys.exit(main())
