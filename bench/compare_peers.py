#!/usr/bin/env python3
"""The snake tracker against scikit-image's active contour and the plain-loop greedy snake.

Same synthetic sequences for every method (a uniformly coloured disc, square and L-shape on a
grey background, sensor noise, moving 2 and 8 px a frame), the same initial contour (the true
outline of the first frame grown by 5 px, a point every 8 px), and each method then starts
every frame from its own result of the previous frame. The methods run one after the other
on each frame (in an order that rotates frame by frame), so machine load hits all of them
alike: compare the RATIOS of one run. One thread: OpenCV held to one, BLAS/OpenMP to one.

Methods:

- ``ours``: ``SnakeTracker`` with its default parameters (the colour range learned once from
  the first frame and the initial contour, given to every method that uses colour);
- ``ours_no_prediction``: the same with ``motion_prediction=False`` (the paper has none);
- ``skimage``: ``skimage.segmentation.active_contour`` as its documentation shows it, on the
  whole RGB frame smoothed by ``skimage.filters.gaussian`` (parameters in SKIMAGE below);
- ``skimage_roi``: the same on a crop around the snake (the tracker's 24 px search margin,
  plus room for the smoothing), as a user tuning it for speed would do;
- ``plain_loop``: ``bench/plain_greedy_snake.py``, the paper's greedy snake as a Python loop
  over points and window positions with Williams & Shah's sequential update, the same energy
  (checked against the vectorised ``greedy_step`` before the run), the same colour balloon.

Accuracy against the known outline: IoU (on a 4× finer grid) and the mean distance of the
snake's points from the outline. Frame 0 (the first fit from the initial contour) is left
out of the figures: they are of tracking.

    source tools/env.sh && python bench/compare_peers.py [--frames 35] [--quick]

Prints a table and the headline ratios; writes bench/out/compare_peers.json.
"""

from __future__ import annotations

import os

for _variable in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_variable, '1')  # before numpy is imported: one thread

import argparse  # noqa: E402
from dataclasses import dataclass, field, replace  # noqa: E402
import json  # noqa: E402
from pathlib import Path  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from plain_greedy_snake import PlainGreedySnake  # noqa: E402

from grasp_common.polygons import object_on_left  # noqa: E402
from grasp_testing import synthetic_images as synthetic  # noqa: E402
from grasp_vision_snakes.algorithm import segmentation_scores  # noqa: E402
from grasp_vision_snakes.algorithm.colour_model import HsvRange, learn_hsv_range  # noqa: E402
from grasp_vision_snakes.algorithm.energies import window_offsets  # noqa: E402
from grasp_vision_snakes.algorithm.features import Region, compute_feature_maps  # noqa: E402
from grasp_vision_snakes.algorithm.geometry import resample_evenly  # noqa: E402
from grasp_vision_snakes.algorithm.greedy import SnakeBatch, greedy_step  # noqa: E402
from grasp_vision_snakes.algorithm.tracker import ObjectSpec, SnakeTracker, TrackerParameters  # noqa: E402

OUT = Path(__file__).resolve().parent / 'out'
NOISE_SIGMA = 6.0  # grey levels per channel
DIRECTION = np.array([np.cos(np.radians(20)), np.sin(np.radians(20))])  # of the motion
INIT_GROWTH_PX = 5.0  # the initial contour: the true outline grown by this
INIT_SPACING_PX = 8.0  # and a point every this many px of it
# scikit-image: tuned on these sequences (python bench/compare_peers.py --tune-skimage, 10
# frames each, skimage_roi; a coarse grid first: sigma 2/3/5, alpha 0.0005/0.002/0.01, beta
# 0.01/0.1/1, gamma 0.001/0.01/0.1). Best mean IoU 0.986-0.988 at sigma 2.5-3, alpha <= 1e-4,
# beta 0.001-0.003, gamma 0.01-0.02. skimage's example values (alpha 0.015, beta 10, or its
# defaults alpha 0.01, beta 0.1) shrink these snakes off the edges within a few frames: the
# smoothed edges pull only a few sigma far, weaker than the contraction, and an object that
# moved 8 px leaves the snake's leading side on flat ground.
SKIMAGE = {
    'sigma': 3.0,  # skimage.filters.gaussian, per channel (its examples' value)
    'alpha': 0.0001,  # length (contraction): nearly none
    'beta': 0.003,  # smoothness
    'w_line': 0.0,  # brightness: the objects differ from the background in colour, not in it
    'w_edge': 1.0,  # edges (sum of the per-channel Sobel magnitudes, skimage's RGB mode)
    'gamma': 0.01,  # time step (its inverse)
    'max_px_move': 1.0,
    'max_num_iter': 2500,  # skimage's default; it stops earlier on convergence
    'convergence': 0.1,
}


@dataclass
class Sequence:
    name: str
    frames: list[np.ndarray]
    outlines: list[list[np.ndarray]]  # per frame, the true outline of each object
    inits: list[np.ndarray]  # per object, the initial contour every method starts from

    @property
    def objects(self) -> int:
        return len(self.inits)


SHAPES = {
    # name: (colour, outline(position, growth) with position the shape's reference point)
    'disc': ((200, 40, 40), lambda p, g: synthetic.disc_outline(p, 50 + g)),
    'square': ((40, 170, 60), lambda p, g: synthetic.square_outline(p, 100 + 2 * g)),
    'L-shape': ((40, 80, 200), lambda p, g: synthetic.l_shape_outline(
        (p[0] - 60 - g, p[1] - 60 - g), 120 + 2 * g, 45 + 2 * g)),
}


def initial_contour(shape: str, position) -> np.ndarray:
    """The true outline at ``position`` grown by INIT_GROWTH_PX, a point every 8 px."""
    grown = SHAPES[shape][1](position, INIT_GROWTH_PX)
    perimeter = np.hypot(*np.diff(np.vstack([grown, grown[:1]]), axis=0).T).sum()
    return object_on_left(resample_evenly(grown, round(perimeter / INIT_SPACING_PX)))


def make_sequence(shapes: list[str], starts: list[np.ndarray], direction: np.ndarray,
                  speed: float, count: int, size: tuple[int, int], seed: int,
                  name: str) -> Sequence:
    """``shapes`` starting at ``starts`` (px), moving ``speed`` px a frame along ``direction``."""
    frames, outlines = [], []
    for index in range(count):
        shift = speed * index * direction
        outlines.append([SHAPES[shape][1](start + shift, 0.0)
                         for shape, start in zip(shapes, starts, strict=True)])
        coverage = np.zeros(size[::-1], np.float32)
        image = np.zeros((*size[::-1], 3), np.float64)
        for shape, outline in zip(shapes, outlines[-1], strict=True):
            share = synthetic.coverage(outline, size[::-1])
            image += share[..., None] * np.asarray(SHAPES[shape][0], float)
            coverage += share
        image += (1.0 - coverage)[..., None] * np.asarray(synthetic.BACKGROUND, float)
        rng = np.random.default_rng(seed * 1000 + index)
        image += rng.normal(0.0, NOISE_SIGMA, image.shape)
        frames.append(np.clip(np.rint(image), 0, 255).astype(np.uint8))
    inits = [initial_contour(shape, start) for shape, start in zip(shapes, starts, strict=True)]
    return Sequence(name, frames, outlines, inits)


def single_object(shape: str, speed: float, count: int, size: tuple[int, int],
                  seed: int) -> Sequence:
    width, height = size
    start = np.array([0.2 * width, 0.25 * height]) if speed > 4 else \
        np.array([0.4 * width, 0.45 * height])
    return make_sequence([shape], [start], DIRECTION, speed, count, size, seed,
                         f'{shape} {speed:g}px')


def three_objects(speed: float, count: int, size: tuple[int, int], seed: int) -> Sequence:
    """Disc, square and L-shape in one frame, one above the other, moving right together."""
    width, height = size
    x = 0.15 * width if speed > 4 else 0.4 * width
    starts = [np.array([x, y * height]) for y in (0.18, 0.5, 0.82)]
    return make_sequence(list(SHAPES), starts, np.array([1.0, 0.0]), speed, count, size,
                         seed, f'3 objects {speed:g}px')


# --- the methods: each has process(rgb) -> (N, 2) polygon or None (lost) ---------------------

class Ours:
    """One SnakeTracker for all the objects of the sequence (it fits them in one batch)."""

    def __init__(self, inits: list[np.ndarray], colours: list[HsvRange],
                 params: TrackerParameters):
        specs = [ObjectSpec(f'object{k}', polygon=init, colour=colour)
                 for k, (init, colour) in enumerate(zip(inits, colours, strict=True))]
        self.tracker = SnakeTracker(specs, params)

    def process(self, rgb: np.ndarray) -> list[np.ndarray | None]:
        results = self.tracker.process(rgb)
        # Iterations in which a snake still moved (the fit runs one more to see it stop).
        self.iterations = max(result.iterations for result in results)
        return [result.polygon for result in results]


class Skimage:
    """skimage.segmentation.active_contour, frame to frame; (x, y) here, (row, col) there.

    Full frame: the image is smoothed once per frame and each snake fitted on it. ROI: each
    snake is fitted on a crop around it, smoothed on its own.
    """

    def __init__(self, inits: list[np.ndarray], roi_margin: int | None, settings: dict):
        from skimage.filters import gaussian
        from skimage.segmentation import active_contour

        self.gaussian, self.active_contour = gaussian, active_contour
        self.snakes = [np.asarray(init, float).copy() for init in inits]
        self.roi_margin = roi_margin
        self.settings = dict(settings)
        self.sigma = self.settings.pop('sigma')

    def process(self, rgb: np.ndarray) -> list[np.ndarray]:
        smooth_frame = None
        for index, snake in enumerate(self.snakes):
            if self.roi_margin is None:
                if smooth_frame is None:
                    smooth_frame = self.gaussian(rgb, sigma=self.sigma, channel_axis=-1,
                                                 preserve_range=False)
                origin, smooth = np.zeros(2), smooth_frame
            else:
                region = Region.around(snake, self.roi_margin + int(np.ceil(3 * self.sigma)),
                                       rgb.shape)
                origin = np.array([region.x0, region.y0], float)
                smooth = self.gaussian(rgb[region.y0:region.y1, region.x0:region.x1],
                                       sigma=self.sigma, channel_axis=-1, preserve_range=False)
            rows_cols = (snake - origin)[:, ::-1]
            fitted = self.active_contour(smooth, rows_cols, boundary_condition='periodic',
                                         **self.settings)
            self.snakes[index] = fitted[:, ::-1] + origin
        return [snake.copy() for snake in self.snakes]


class Plain:
    def __init__(self, inits: list[np.ndarray], colours: list[HsvRange],
                 params: TrackerParameters):
        self.snakes = [PlainGreedySnake(init, colour, params.greedy, params.search_margin_px,
                                        params.edge_blur_sigma, params.mask_closing_px)
                       for init, colour in zip(inits, colours, strict=True)]

    def process(self, rgb: np.ndarray) -> list[np.ndarray]:
        polygons = [snake.process(rgb) for snake in self.snakes]
        self.iterations = max(snake.moving_iterations for snake in self.snakes)
        return polygons


def make_methods(sequence: Sequence, colours: list[HsvRange], skimage_settings: dict,
                 names: list[str]) -> dict:
    params = TrackerParameters()
    inits = sequence.inits
    makers = {
        'ours': lambda: Ours(inits, colours, params),
        'ours_no_prediction': lambda: Ours(inits, colours,
                                           replace(params, motion_prediction=False)),
        'skimage': lambda: Skimage(inits, None, skimage_settings),
        'skimage_roi': lambda: Skimage(inits, params.search_margin_px, skimage_settings),
        'plain_loop': lambda: Plain(inits, colours, params),
    }
    return {name: makers[name]() for name in names}


# --- accuracy ---------------------------------------------------------------------------

def iou_near(polygon: np.ndarray, outline: np.ndarray) -> float:
    """segmentation_scores.iou on a crop around both polygons (the full 640×480 grid is slow)."""
    both = np.vstack([polygon, outline])
    x0, y0 = np.floor(both.min(axis=0)).astype(int) - 3
    x1, y1 = np.ceil(both.max(axis=0)).astype(int) + 4
    shift = np.array([x0, y0], float)
    return segmentation_scores.iou(polygon - shift, outline - shift, (y1 - y0, x1 - x0),
                                   supersample=4)


@dataclass
class Record:
    times_ms: list[float] = field(default_factory=list)
    cpu_ms: list[float] = field(default_factory=list)  # CPU time of this thread per frame
    iou: list[float] = field(default_factory=list)
    boundary_px: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)  # greedy methods: per frame
    lost: int = 0

    def add(self, elapsed_s: float, cpu_s: float, polygons: list[np.ndarray | None],
            outlines: list[np.ndarray]) -> None:
        """One frame: its time, and the accuracy of each object's snake."""
        self.times_ms.append(elapsed_s * 1000)
        self.cpu_ms.append(cpu_s * 1000)
        for polygon, outline in zip(polygons, outlines, strict=True):
            if polygon is None or len(polygon) < 3 or not np.all(np.isfinite(polygon)):
                self.lost += 1
                self.iou.append(0.0)
                continue
            self.iou.append(iou_near(polygon, outline))
            self.boundary_px.append(segmentation_scores.mean_boundary_distance(polygon, outline))

    def summary(self) -> dict:
        ms = np.array(self.times_ms)
        return {
            'median_ms': round(float(np.median(ms)), 3),
            'p95_ms': round(float(np.percentile(ms, 95)), 3),
            'cpu_median_ms': round(float(np.median(self.cpu_ms)), 3),
            'iou_mean': round(float(np.mean(self.iou)), 4),
            'iou_min': round(float(np.min(self.iou)), 4),
            'boundary_px_mean': round(float(np.mean(self.boundary_px)), 3)
            if self.boundary_px else None,
            'iterations_mean': round(float(np.mean(self.iterations)), 2)
            if self.iterations else None,
            'lost': self.lost,  # object-frames without a polygon
            'frames': len(ms),
        }


def learned_colours(sequence: Sequence) -> list[HsvRange]:
    """Each object's colour range, learned once from frame 0 inside its initial contour."""
    return [learn_hsv_range(sequence.frames[0], init) for init in sequence.inits]


def run_sequence(sequence: Sequence, names: list[str], skimage_settings: dict) -> dict:
    methods = make_methods(sequence, learned_colours(sequence), skimage_settings, names)
    records = {name: Record() for name in names}
    for index, (rgb, outlines) in enumerate(zip(sequence.frames, sequence.outlines,
                                                strict=True)):
        shift = index % len(names)
        for name in names[shift:] + names[:shift]:  # a rotating order: no method always first
            started, started_cpu = time.perf_counter(), time.thread_time()
            polygons = methods[name].process(rgb)
            elapsed = time.perf_counter() - started
            cpu = time.thread_time() - started_cpu
            if index > 0:
                records[name].add(elapsed, cpu, polygons, outlines)
                if hasattr(methods[name], 'iterations'):
                    records[name].iterations.append(methods[name].iterations)
    return records


def energy_check(sequence: Sequence) -> float:
    """Largest difference between the plain loop's and greedy_step's energies (should be 0)."""
    rgb = sequence.frames[0]
    params = TrackerParameters()
    worst = 0.0
    for init, colour in zip(sequence.inits, learned_colours(sequence), strict=True):
        plain = PlainGreedySnake(init, colour, params.greedy)
        region = Region.around(init, params.search_margin_px, rgb.shape)
        maps = compute_feature_maps(rgb, [region], [colour], params.greedy.window,
                                    params.edge_blur_sigma, params.mask_closing_px)
        step = greedy_step(init.astype(float), SnakeBatch.of([init]), maps, params.greedy,
                           window_offsets(params.greedy.window), (rgb.shape[1], rgb.shape[0]))
        worst = max(worst, float(np.abs(plain.energies_now(rgb) - step.energies).max()))
    return worst


METHODS = ['ours', 'ours_no_prediction', 'skimage', 'skimage_roi', 'plain_loop']


def combine(records: list[Record]) -> Record:
    total = Record()
    for record in records:
        total.times_ms += record.times_ms
        total.cpu_ms += record.cpu_ms
        total.iou += record.iou
        total.boundary_px += record.boundary_px
        total.iterations += record.iterations
        total.lost += record.lost
    return total


def print_table(rows: list[dict]) -> None:
    print(f'{"sequence":<14} {"method":<19} {"median ms":>9} {"p95 ms":>8} {"CPU ms":>7} '
          f'{"IoU":>6} {"IoU min":>7} {"boundary px":>11} {"iters":>5} {"lost":>4}')
    for r in rows:
        boundary = f'{r["boundary_px_mean"]:.2f}' if r['boundary_px_mean'] is not None else '-'
        iterations = f'{r["iterations_mean"]:.1f}' if r['iterations_mean'] is not None else '-'
        print(f'{r["sequence"]:<14} {r["method"]:<19} {r["median_ms"]:>9.2f} '
              f'{r["p95_ms"]:>8.2f} {r["cpu_median_ms"]:>7.2f} {r["iou_mean"]:>6.3f} '
              f'{r["iou_min"]:>7.3f} '
              f'{boundary:>11} {iterations:>5} {r["lost"]:>4}')


SPEEDS = (2.0, 8.0)


def sequences_for(args) -> list[Sequence]:
    """The six single-object sequences: each shape at each speed."""
    pairs = [(shape, speed) for shape in SHAPES for speed in SPEEDS]
    return [single_object(shape, speed, args.frames, args.size, seed)
            for seed, (shape, speed) in enumerate(pairs)]


def multi_sequences_for(args) -> list[Sequence]:
    return [three_objects(speed, args.frames, args.size, 100 + seed)
            for seed, speed in enumerate(SPEEDS)]


def tune_skimage(args) -> None:
    """A small grid over skimage's parameters on every sequence (skimage_roi: faster)."""
    sequences = sequences_for(args)
    grid = [
        {'sigma': sigma, 'alpha': alpha, 'beta': beta, 'gamma': gamma}
        for sigma in (2.5, 3.0, 4.0)
        for alpha in (0.0, 0.0001, 0.0005, 0.001)
        for beta in (0.001, 0.003, 0.01, 0.03)
        for gamma in (0.005, 0.01, 0.02)
    ]
    print(f'{"sigma":>5} {"alpha":>6} {"beta":>5} {"gamma":>6} {"ms":>7} {"IoU":>6} '
          f'{"IoU min":>7} {"boundary px":>11}')
    for changes in grid:
        settings = {**SKIMAGE, **changes}
        records = [run_sequence(s, ['skimage_roi'], settings)['skimage_roi'] for s in sequences]
        r = combine(records).summary()
        print(f'{changes["sigma"]:>5} {changes["alpha"]:>6} {changes["beta"]:>5} '
              f'{changes["gamma"]:>6} {r["median_ms"]:>7.1f} {r["iou_mean"]:>6.3f} '
              f'{r["iou_min"]:>7.3f} {r["boundary_px_mean"]:>11.2f}', flush=True)


def measure(sequences: list[Sequence], label: str) -> tuple[list[dict], dict]:
    """Rows per sequence and method, and the summary per method over ``sequences``."""
    rows, per_method = [], {name: [] for name in METHODS}
    for sequence in sequences:
        for name, record in run_sequence(sequence, METHODS, SKIMAGE).items():
            per_method[name].append(record)
            rows.append({'sequence': sequence.name, 'method': name, **record.summary()})
    overall = {name: combine(records).summary() for name, records in per_method.items()}
    rows += [{'sequence': label, 'method': name, **s} for name, s in overall.items()]
    return rows, overall


def headline(overall: dict, suffix: str = '') -> dict:
    """The ratios of median time per frame, and the accuracies, of one set of sequences."""

    def ratio(slow: str, fast: str = 'ours', key: str = 'median_ms') -> float:
        return round(overall[slow][key] / overall[fast][key], 2)

    figures = {
        'ours_ms_median': overall['ours']['median_ms'],
        'ours_cpu_ms_median': overall['ours']['cpu_median_ms'],
        'speedup_cpu_vs_skimage': ratio('skimage', key='cpu_median_ms'),
        'speedup_cpu_vs_skimage_roi': ratio('skimage_roi', key='cpu_median_ms'),
        'speedup_cpu_vs_plain_loop': ratio('plain_loop', key='cpu_median_ms'),
        'speedup_cpu_vs_plain_loop_no_prediction': ratio('plain_loop', 'ours_no_prediction',
                                                         'cpu_median_ms'),
        'speedup_vs_skimage': ratio('skimage'),
        'speedup_vs_skimage_roi': ratio('skimage_roi'),
        'speedup_vs_plain_loop': ratio('plain_loop'),
        'speedup_vs_plain_loop_no_prediction': ratio('plain_loop', 'ours_no_prediction'),
    }
    for name in METHODS:
        figures[f'iou_{name}'] = overall[name]['iou_mean']
        figures[f'boundary_px_{name}'] = overall[name]['boundary_px_mean']
    return {f'{key}{suffix}': value for key, value in figures.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=35, help='frames per sequence')
    parser.add_argument('--quick', action='store_true', help='12 frames per sequence')
    parser.add_argument('--size', type=lambda s: tuple(int(v) for v in s.split('x')),
                        default=(640, 480), help='WIDTHxHEIGHT (default 640x480)')
    parser.add_argument('--no-multi', action='store_true',
                        help='leave out the sequences with three objects in one frame')
    parser.add_argument('--tune-skimage', action='store_true',
                        help='print a small grid of skimage parameters instead')
    parser.add_argument('--output', type=Path, default=OUT / 'compare_peers.json')
    args = parser.parse_args()
    if args.quick:
        args.frames = min(args.frames, 12)
    cv2.setNumThreads(1)
    if args.tune_skimage:
        tune_skimage(args)
        return
    singles = sequences_for(args)
    multis = [] if args.no_multi else multi_sequences_for(args)
    difference = max(energy_check(s) for s in singles[::2] + multis[:1])
    print(f'plain loop vs vectorised greedy_step, same snakes: largest energy difference '
          f'{difference:.2g}')
    if difference > 1e-9:
        raise SystemExit('the plain loop does not compute the tracker\'s energy: fix it first')
    rows, overall = measure(singles, 'all single')
    summary = {'image': '{}x{}'.format(*args.size), 'frames_per_sequence': args.frames,
               **headline(overall)}
    if multis:
        multi_rows, multi_overall = measure(multis, 'all 3 objects')
        rows += multi_rows
        summary.update(headline(multi_overall, '_three_objects'))
    summary['energy_check_max_difference'] = difference
    summary['skimage_settings'] = SKIMAGE
    print(f'{len(singles)} single-object sequences and {len(multis)} with three objects, '
          f'{args.frames} frames each, {summary["image"]}, noise sigma {NOISE_SIGMA:g}; '
          'frame 0 (the first fit) left out; time per frame (all objects)')
    print_table(rows)
    print('ratios of median time per frame, one interleaved run (single objects; '
          'three objects in one frame)')
    for key in ('speedup_vs_skimage', 'speedup_vs_skimage_roi', 'speedup_vs_plain_loop',
                'speedup_vs_plain_loop_no_prediction', 'speedup_cpu_vs_skimage',
                'speedup_cpu_vs_skimage_roi', 'speedup_cpu_vs_plain_loop',
                'speedup_cpu_vs_plain_loop_no_prediction', 'iou_ours', 'iou_skimage',
                'iou_skimage_roi', 'iou_plain_loop'):
        multi = summary.get(f'{key}_three_objects')
        print(f'{key}: {summary[key]}' + (f'; {multi}' if multi is not None else ''))
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps({'summary': summary, 'rows': rows}, indent=2))
    print(f'wrote {args.output}')


if __name__ == '__main__':
    main()
