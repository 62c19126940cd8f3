#!/usr/bin/env python3
"""The tracker on real video: DAVIS's J and F per sequence, against three baselines.

    source tools/env.sh && python bench/real_video.py --data DIR [--sequences a b ...]
        [--methods tracker hsv_box still skimage] [--pictures N] [--json OUT.json]

DIR is in the DAVIS 2016 layout: ``JPEGImages/480p/<sequence>/NNNNN.jpg`` and
``Annotations/480p/<sequence>/NNNNN.png`` (0 background, anything else the object). Each
method starts from the outline of the first mask (its largest region, a point every 8 px)
and then runs on its own, frame after frame:

- ``tracker``: ``SnakeTracker`` with the default parameters (``appearance: histogram``);
- ``hsv_box``: the same tracker with the paper's colour model (``appearance: hsv_box``);
- ``still``: the first polygon left where it is (a tracker below it has made things worse);
- ``skimage``: ``skimage.segmentation.active_contour`` frame to frame on a crop around the
  snake, with the weights bench/compare_peers.py tuned.

``--outline-offset PX`` starts every method from the first mask grown (or, negative, shrunk)
by PX instead: how the tracker copes with an outline drawn a few pixels off.

Scores as DAVIS scores them (``segmentation_scores``): J the mean IoU, F the boundary
F-measure, over every frame but the first and the last; a frame without a polygon counts 0.
For the tracker it also counts how often its status said OK, WARN or ERROR and the mean IoU
of those frames, and times ``SnakeTracker.process`` per frame (per object-frame: one object).
``--pictures N`` draws every N-th frame with the truth and each method's outline into
bench/out/real_video/ (beside ``--json``; the frames' licence does not let them be committed).

``--track-bag`` also writes each sequence as a rosbag2 MCAP bag (``sensor_msgs/Image`` rgb8
on ``/camera/image_raw``, 30 Hz, in a temporary folder) and runs the installed ``track_bag``
on it with the first polygon as its ``--init``, as a user replaying a recording would:
track_bag's own time (its summary: from the first frame read to the last written, decoding
and writing included) against the budget of 20 ms a frame, and the wall-clock time of the
whole command (Python's start-up and imports, about 0.6 s, included).
"""

from __future__ import annotations

import os

for _variable in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_variable, '1')  # before numpy is imported: one thread

import argparse  # noqa: E402
from dataclasses import dataclass, field, replace  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import re  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from grasp_vision_snakes.algorithm.features import Region  # noqa: E402
from grasp_vision_snakes.algorithm.segmentation_scores import (  # noqa: E402
    contour_accuracy,
    polygon_from_mask,
    polygon_to_mask,
    region_similarity,
    sequence_mean,
)
from grasp_vision_snakes.algorithm.track_status import TrackLevel  # noqa: E402
from grasp_vision_snakes.algorithm.tracker import ObjectSpec, SnakeTracker, TrackerParameters  # noqa: E402

OUT = Path(__file__).resolve().parent / 'out'
METHODS = ('tracker', 'hsv_box', 'still', 'skimage')
SKIMAGE = {  # compare_peers.py's tuned weights (see bench/README.md)
    'sigma': 3.0, 'alpha': 0.0001, 'beta': 0.003, 'w_line': 0.0, 'w_edge': 1.0,
    'gamma': 0.01, 'max_px_move': 1.0, 'max_num_iter': 2500, 'convergence': 0.1,
}
SKIMAGE_MARGIN = 24


class DataError(ValueError):
    pass


@dataclass
class Sequence:
    name: str
    frames: list[Path]
    masks: list[Path]

    def frame(self, index: int) -> np.ndarray:
        bgr = cv2.imread(str(self.frames[index]), cv2.IMREAD_COLOR)
        if bgr is None:
            raise DataError(f'{self.frames[index]}: not an image OpenCV can read')
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def mask(self, index: int) -> np.ndarray:
        mask = cv2.imread(str(self.masks[index]), cv2.IMREAD_GRAYSCALE)
        if mask is None:
            raise DataError(f'{self.masks[index]}: not an image OpenCV can read')
        return mask > 0


def find_sequences(data: Path, names: list[str] | None) -> list[Sequence]:
    """The sequences of a DAVIS-layout folder whose every frame has a mask of the same name."""
    images, annotations = data / 'JPEGImages' / '480p', data / 'Annotations' / '480p'
    if not images.is_dir() or not annotations.is_dir():
        raise DataError(f'{data}: expected the DAVIS layout, JPEGImages/480p/<sequence>/ and '
                        'Annotations/480p/<sequence>/')
    available = sorted(p.name for p in images.iterdir() if p.is_dir())
    chosen = names or available
    unknown = sorted(set(chosen) - set(available))
    if unknown:
        raise DataError(f'no such sequence in {images}: {", ".join(unknown)}; '
                        f'there are {", ".join(available)}')
    sequences = []
    for name in chosen:
        frames = sorted(p for p in (images / name).iterdir()
                        if p.suffix.lower() in ('.jpg', '.jpeg', '.png'))
        masks = [annotations / name / f'{p.stem}.png' for p in frames]
        missing = [m.name for m in masks if not m.is_file()]
        if missing or len(frames) < 2:
            raise DataError(f'{name}: {len(frames)} frames, masks missing for '
                            f'{", ".join(missing[:5]) or "none"}')
        sequences.append(Sequence(name, frames, masks))
    return sequences


@dataclass
class MethodRun:
    """One method on one sequence: per-frame scores, times and statuses."""

    j: list[float] = field(default_factory=list)
    f: list[float] = field(default_factory=list)
    ms: list[float] = field(default_factory=list)
    levels: list[int] = field(default_factory=list)
    polygons: list[np.ndarray | None] = field(default_factory=list)


class StillPolygon:
    def __init__(self, polygon: np.ndarray):
        self.polygon = polygon

    def process(self, rgb: np.ndarray) -> tuple[np.ndarray | None, int]:
        return self.polygon, TrackLevel.OK


class TrackerMethod:
    def __init__(self, polygon: np.ndarray, params: TrackerParameters, appearance: str | None):
        spec = ObjectSpec('object', polygon=polygon) if appearance is None else \
            ObjectSpec('object', polygon=polygon, appearance=appearance)
        self.tracker = SnakeTracker([spec], params)

    def process(self, rgb: np.ndarray) -> tuple[np.ndarray | None, int]:
        result = self.tracker.process(rgb)[0]
        return result.polygon, int(result.level)


class SkimageMethod:
    """active_contour frame to frame on a crop around the snake; (row, col) there."""

    def __init__(self, polygon: np.ndarray):
        from skimage.filters import gaussian
        from skimage.segmentation import active_contour

        self.gaussian, self.active_contour = gaussian, active_contour
        self.snake = np.asarray(polygon, float)
        self.settings = dict(SKIMAGE)
        self.sigma = self.settings.pop('sigma')

    def process(self, rgb: np.ndarray) -> tuple[np.ndarray | None, int]:
        region = Region.around(self.snake, SKIMAGE_MARGIN + int(np.ceil(3 * self.sigma)),
                               rgb.shape)
        origin = np.array([region.x0, region.y0], float)
        smooth = self.gaussian(rgb[region.y0:region.y1, region.x0:region.x1], sigma=self.sigma,
                               channel_axis=-1, preserve_range=False)
        fitted = self.active_contour(smooth, (self.snake - origin)[:, ::-1],
                                     boundary_condition='periodic', **self.settings)
        self.snake = fitted[:, ::-1] + origin
        return self.snake, TrackLevel.OK


def make_method(name: str, polygon: np.ndarray, params: TrackerParameters):
    if name == 'tracker':
        return TrackerMethod(polygon, params, None)
    if name == 'hsv_box':
        return TrackerMethod(polygon, params, 'hsv_box')
    if name == 'still':
        return StillPolygon(polygon)
    if name == 'skimage':
        return SkimageMethod(polygon)
    raise ValueError(f'unknown method {name!r}; choose from {", ".join(METHODS)}')


def first_outline(mask: np.ndarray, offset_px: int = 0) -> np.ndarray | None:
    """The polygon every method starts from: the first mask's outline, grown (> 0) or shrunk
    (< 0) by ``offset_px`` first, as a hand-drawn outline a few pixels off would be."""
    if offset_px:
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * abs(offset_px) + 1,) * 2)
        change = cv2.dilate if offset_px > 0 else cv2.erode
        mask = change(mask.astype(np.uint8), disc) > 0
    return polygon_from_mask(mask)


def run_sequence(sequence: Sequence, methods: list[str], params: TrackerParameters,
                 offset_px: int = 0) -> dict[str, MethodRun]:
    first_mask = sequence.mask(0)
    polygon = first_outline(first_mask, offset_px)
    if polygon is None:
        raise DataError(f'{sequence.name}: the first mask is empty')
    trackers = {name: make_method(name, polygon, params) for name in methods}
    runs = {name: MethodRun() for name in methods}
    for index in range(len(sequence.frames)):
        rgb, truth = sequence.frame(index), sequence.mask(index)
        for name, tracker in trackers.items():
            started = time.perf_counter()
            outline, level = tracker.process(rgb)
            elapsed = (time.perf_counter() - started) * 1000
            predicted = polygon_to_mask(outline, truth.shape)
            run = runs[name]
            run.j.append(region_similarity(predicted, truth))
            run.f.append(contour_accuracy(predicted, truth))
            run.ms.append(elapsed)
            run.levels.append(level)
            run.polygons.append(None if outline is None else np.array(outline, float))
    return runs


def level_table(runs: list[MethodRun]) -> dict[str, dict[str, float]]:
    """How often the status said OK / WARN / ERROR, and the mean IoU of those frames."""
    table = {}
    for level in TrackLevel:
        scores = [j for run in runs for j, seen in zip(run.j[1:-1], run.levels[1:-1],
                                                        strict=True) if seen == level]
        table[level.name] = {'frames': len(scores),
                             'mean_iou': float(np.mean(scores)) if scores else float('nan')}
    return table


def draw_pictures(sequence: Sequence, runs: dict[str, MethodRun], every: int,
                  out: Path) -> None:
    colours = {'tracker': (0, 255, 0), 'hsv_box': (255, 0, 255), 'still': (255, 255, 0),
               'skimage': (0, 128, 255)}
    folder = out / sequence.name
    folder.mkdir(parents=True, exist_ok=True)
    for index in range(0, len(sequence.frames), every):
        bgr = cv2.cvtColor(sequence.frame(index), cv2.COLOR_RGB2BGR)
        truth = sequence.mask(index).astype(np.uint8)
        contours, _ = cv2.findContours(truth, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(bgr, contours, -1, (255, 255, 255), 1)
        for name, run in runs.items():
            outline = run.polygons[index]
            if outline is not None:
                cv2.polylines(bgr, [np.round(outline).astype(np.int32)], True,
                              colours.get(name, (0, 0, 255)), 1, cv2.LINE_AA)
        cv2.putText(bgr, f'{sequence.name} {index}  truth white, '
                    + ', '.join(f'{n} {c}' for n, c in [('tracker', 'green'), ('hsv', 'magenta'),
                                                        ('still', 'cyan'), ('skimage', 'orange')]
                                if n in runs or (n == 'hsv' and 'hsv_box' in runs)),
                    (5, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
        cv2.imwrite(str(folder / f'{index:05d}.jpg'), bgr)


TRACK_BAG_BUDGET_MS = 20.0  # a frame
TRACK_BAG_SUMMARY = re.compile(r'track_bag: (\d+) frames of \S+ in ([\d.]+) s')


def write_sequence_bag(sequence: Sequence, path: Path, rate: float = 30.0) -> None:
    """The sequence as a rosbag2 MCAP directory of rgb8 images on /camera/image_raw."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Image

    from grasp_bags.writer import BagWriter

    with BagWriter(path, compression='lz4') as bag:
        for index in range(len(sequence.frames)):
            rgb = np.ascontiguousarray(sequence.frame(index))
            stamp_ns = 1_700_000_000 * 10**9 + round(index * 1e9 / rate)
            message = Image(height=rgb.shape[0], width=rgb.shape[1], encoding='rgb8',
                            step=rgb.shape[1] * 3, data=rgb.tobytes())
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, 10**9)
            message.header.frame_id = 'camera_optical_frame'
            bag.write('/camera/image_raw', 'sensor_msgs/msg/Image', stamp_ns,
                      serialize_message(message))


def time_track_bag(sequence: Sequence) -> dict:
    """Wall-clock seconds of the installed track_bag on the sequence's bag (and its own)."""
    from grasp_testing.processes import installed_executable

    polygon = polygon_from_mask(sequence.mask(0))
    with tempfile.TemporaryDirectory(prefix='real_video_') as folder:
        bag, output, init = Path(folder) / 'bag', Path(folder) / 'out', Path(folder) / 'init.yaml'
        write_sequence_bag(sequence, bag)
        points = ', '.join(f'[{x:.1f}, {y:.1f}]' for x, y in polygon)
        init.write_text(f'objects:\n  object: {{polygon: [{points}]}}\n')
        command = [str(installed_executable('grasp_vision_snakes', 'track_bag')), str(bag),
                   '--init', str(init), '--output', str(output), '--quiet']
        started = time.perf_counter()
        result = subprocess.run(command, capture_output=True, text=True, timeout=600)
        wall = time.perf_counter() - started
    match = TRACK_BAG_SUMMARY.search(result.stdout)
    if result.returncode != 0 or match is None:
        raise DataError(f'{sequence.name}: track_bag failed (exit {result.returncode}): '
                        f'{result.stderr.strip()[-500:] or result.stdout.strip()[-500:]}')
    frames, tracking = int(match.group(1)), float(match.group(2))
    budget = frames * TRACK_BAG_BUDGET_MS / 1000
    return {'frames': frames, 'wall_s': round(wall, 2), 'tracking_s': tracking,
            'budget_s': round(budget, 2), 'within_budget': tracking <= budget}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--data', type=Path, required=True, help='a folder in the DAVIS layout')
    parser.add_argument('--sequences', nargs='*', help='default: every sequence in DATA')
    parser.add_argument('--methods', nargs='*', default=list(METHODS), choices=METHODS)
    parser.add_argument('--pictures', type=int, default=0, metavar='N',
                        help='draw every N-th frame into real_video/ beside the --json file '
                        '(default bench/out/real_video/; 0: none)')
    parser.add_argument('--json', type=Path, default=OUT / 'real_video.json')
    parser.add_argument('--outline-offset', type=int, default=0, metavar='PX',
                        help='start from the first mask grown (> 0) or shrunk (< 0) by PX: '
                        'an outline drawn by hand a few pixels off')
    parser.add_argument('--track-bag', action='store_true',
                        help='also time the installed track_bag on a bag of each sequence')
    parser.add_argument('--set', nargs='*', default=[], metavar='NAME=VALUE',
                        help='tracker parameters to change, e.g. search_margin_px=32')
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    try:
        sequences = find_sequences(args.data, args.sequences)
    except DataError as error:
        print(f'real_video: {error}', file=sys.stderr)
        return 2
    params = TrackerParameters()
    for assignment in args.set:
        key, _, value = assignment.partition('=')
        current = getattr(params, key, None)
        if not isinstance(current, (bool, int, float)) or not value:
            print(f'real_video: --set {assignment}: not NAME=VALUE of a number or true/false '
                  'field of TrackerParameters', file=sys.stderr)
            return 2
        try:
            parsed = value == 'true' if isinstance(current, bool) else type(current)(value)
        except ValueError:
            print(f'real_video: --set {assignment}: {value!r} is not a {type(current).__name__}',
                  file=sys.stderr)
            return 2
        params = replace(params, **{key: parsed})
    methods = list(dict.fromkeys(args.methods))
    summary: dict[str, dict] = {}
    all_runs: dict[str, list[MethodRun]] = {m: [] for m in methods}
    header = f'{"sequence":22s} {"frames":>6s} ' + ' '.join(
        f'{m + " J":>11s} {m + " F":>11s}' for m in methods) + '   ms/frame (' + \
        ', '.join(methods) + ')'
    print(header)
    for sequence in sequences:
        try:
            runs = run_sequence(sequence, methods, params, args.outline_offset)
        except DataError as error:
            print(f'real_video: {error}', file=sys.stderr)
            return 2
        for name, run in runs.items():
            all_runs[name].append(run)
        summary[sequence.name] = {
            name: {'J': sequence_mean(run.j), 'F': sequence_mean(run.f),
                   'ms_median': float(np.median(run.ms[1:])),
                   'ms_p95': float(np.percentile(run.ms[1:], 95)),
                   'frames': len(run.j)}
            for name, run in runs.items()
        }
        row = summary[sequence.name]
        print(f'{sequence.name:22s} {len(sequence.frames):6d} ' + ' '.join(
            f'{row[m]["J"]:11.3f} {row[m]["F"]:11.3f}' for m in methods) + '   ' + ', '.join(
            f'{row[m]["ms_median"]:.1f}' for m in methods), flush=True)
        if args.pictures > 0:
            draw_pictures(sequence, runs, args.pictures, args.json.parent / 'real_video')
    means = {m: {'J': float(np.mean([summary[s][m]['J'] for s in summary])),
                 'F': float(np.mean([summary[s][m]['F'] for s in summary]))} for m in methods}
    print(f'{"mean":22s} {"":6s} ' + ' '.join(
        f'{means[m]["J"]:11.3f} {means[m]["F"]:11.3f}' for m in methods))
    report: dict = {'sequences': summary, 'mean': means}
    for name in ('tracker', 'hsv_box'):
        if name in methods:
            times = np.concatenate([run.ms[1:] for run in all_runs[name]])
            report[f'{name}_ms'] = {'median': float(np.median(times)),
                                    'p95': float(np.percentile(times, 95)),
                                    'max': float(times.max())}
            report[f'{name}_status'] = level_table(all_runs[name])
            print(f'{name}: ms per object-frame median {report[f"{name}_ms"]["median"]:.1f}, '
                  f'p95 {report[f"{name}_ms"]["p95"]:.1f}, max {report[f"{name}_ms"]["max"]:.1f}')
            print(f'{name} status: ' + ', '.join(
                f'{level} {v["frames"]} frames (IoU {v["mean_iou"]:.2f})'
                for level, v in report[f'{name}_status'].items()))
    if args.track_bag:
        print(f'{"track_bag on a bag of":22s} {"frames":>6s} {"track_bag s":>12s} '
              f'{"budget s":>9s} {"wall s":>8s}')
        report['track_bag'] = {}
        for sequence in sequences:
            try:
                timing = time_track_bag(sequence)
            except (DataError, subprocess.TimeoutExpired) as error:
                print(f'real_video: {error}', file=sys.stderr)
                return 1
            report['track_bag'][sequence.name] = timing
            print(f'{sequence.name:22s} {timing["frames"]:6d} {timing["tracking_s"]:12.2f} '
                  f'{timing["budget_s"]:9.2f} {timing["wall_s"]:8.2f}'
                  f'{"" if timing["within_budget"] else "  over budget"}', flush=True)
    if 'still' in methods and 'tracker' in methods:
        below = [s for s in summary if summary[s]['tracker']['J'] < summary[s]['still']['J']]
        report['tracker_below_still'] = below
        print(f'tracker below the still polygon on: {", ".join(below) or "none"}')
    report['summary'] = {  # what bench/run_all.py puts in bench/results.json
        **{f'{m}_mean_J': round(means[m]['J'], 3) for m in methods},
        **{f'{m}_mean_F': round(means[m]['F'], 3) for m in methods},
        **({'tracker_ms_median': round(report['tracker_ms']['median'], 2),
            'tracker_ms_p95': round(report['tracker_ms']['p95'], 2)}
           if 'tracker' in methods else {}),
        **({'tracker_below_still': report['tracker_below_still']}
           if 'tracker_below_still' in report else {}),
        **({'track_bag_within_budget': all(t['within_budget']
                                           for t in report['track_bag'].values())}
           if 'track_bag' in report else {}),
        'sequences': len(summary),
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=2))
    print(f'figures in {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
