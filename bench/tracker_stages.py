#!/usr/bin/env python3
"""Where a frame of the snake tracker goes: features, fit, judgement, sub-pixel outline.

On compare_peers' six single-object sequences (640×480, one object a frame), times each stage
of ``SnakeTracker.process`` by wrapping the functions it calls with a timer (a few µs of
overhead each). Twice: *warm*, the tracker alone frame after frame, and *cold*, the
plain-loop snake run on each frame before the tracker, as in compare_peers, whose 38 ms of
Python between two frames leave the caches to the tracker cold. Also counts the greedy
iterations a frame and the time of one (``_greedy_step`` + ``keep_valid_moves``), and what one
step costs for fewer points of the same snake (the part of it that is numpy's per-call cost).

    source tools/env.sh && python bench/tracker_stages.py [--frames 35] [--kernel numpy]

``--kernel``: what runs the fit (default numpy, the vectorised reference, whose greedy step
and validation pass are timed per call; with numba those run inside the compiled kernel and
their rows stay empty: ``bench/greedy_kernel.py`` compares the two).

Not run by ``run_all.py``: a diagnosis for whoever makes the tracker faster.
"""

from __future__ import annotations

import os

for _variable in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'):
    os.environ.setdefault(_variable, '1')  # before numpy is imported: one thread

import argparse  # noqa: E402
from collections import defaultdict  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
import time  # noqa: E402

import compare_peers  # noqa: E402
import cv2  # noqa: E402
import numpy as np  # noqa: E402
from timing import timed  # noqa: E402

from grasp_vision_snakes.algorithm import features, greedy, tracker  # noqa: E402
from grasp_vision_snakes.algorithm.energies import window_offsets  # noqa: E402

STAGES = (
    # (label, owner, attribute): the function of ``owner`` timed as stage ``label``
    ('features', tracker, 'compute_feature_maps'),
    ('fit', tracker, 'fit_snakes'),
    ('judge', tracker.SnakeTracker, '_judge'),
    ('sub-pixel outline', tracker.SnakeTracker, '_refine'),
    ('process (the frame)', tracker.SnakeTracker, 'process'),
    ('greedy step', greedy, '_greedy_step'),
    ('validation pass', greedy, 'keep_valid_moves'),
)


@dataclass
class Timings:
    per_frame: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    per_call: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    iterations: list[int] = field(default_factory=list)  # moving iterations a frame


def run(sequences: list, cold: bool, kernel: str = 'numpy') -> Timings:
    """Each stage's time in frames 1.. of every sequence (frame 0, the first fit, left out)."""
    current: dict[str, list[float]] = {label: [] for label, _, _ in STAGES}
    originals = [(owner, name, getattr(owner, name)) for _, owner, name in STAGES]
    timings = Timings()
    try:
        for label, owner, name in STAGES:
            setattr(owner, name, timed(getattr(owner, name), current[label]))
        for sequence in sequences:
            colours = compare_peers.learned_colours(sequence)
            params = tracker.with_greedy(tracker.TrackerParameters(), kernel=kernel)
            ours = compare_peers.Ours(sequence.inits, colours, params)
            plain = compare_peers.Plain(sequence.inits, colours, params) if cold else None
            for index, frame in enumerate(sequence.frames):
                if plain is not None:
                    plain.process(frame)
                ours.process(frame)
                if index > 0:
                    timings.iterations.append(ours.iterations)
                    for label, calls in current.items():
                        timings.per_frame[label].append(sum(calls))
                        timings.per_call[label].extend(calls)
                for calls in current.values():
                    calls.clear()
    finally:
        for owner, name, function in originals:
            setattr(owner, name, function)
    return timings


def print_table(timings: Timings, title: str) -> None:
    frame = np.median(timings.per_frame['process (the frame)']) * 1e3
    print(f'{title}: {len(timings.iterations)} frames, moving iterations a frame: mean '
          f'{np.mean(timings.iterations):.2f}, median {np.median(timings.iterations):g}')
    print(f'  {"stage":<20} {"median ms a frame":>17} {"share":>6} {"median us a call":>16}')
    for label, _, _ in STAGES:
        per_frame = np.median(timings.per_frame[label]) * 1e3
        calls = timings.per_call[label]
        per_call = np.median(calls) * 1e6 if calls else 0.0
        print(f'  {label:<20} {per_frame:>17.3f} {per_frame / frame:>6.0%} {per_call:>16.1f}')


def step_cost_by_points(sequence, repeats: int = 2000) -> list[tuple[int, float]]:
    """Median µs of one greedy step for the sequence's first snake and for subsets of its
    points: how much of a step is numpy's fixed cost per call, which does not shrink with
    the points."""
    frame, snake = sequence.frames[0], sequence.inits[0]
    params = tracker.TrackerParameters()
    colour = compare_peers.learned_colours(sequence)[0]
    region = features.Region.around(snake, params.search_margin_px, frame.shape)
    maps = features.compute_feature_maps(frame, [region], [colour], params.greedy.window)
    costs = []
    for every in (1, 2, 4, 8):
        points = np.round(snake[::every])
        batch = greedy.SnakeBatch.of([points])
        fixed = greedy._FitConstants(batch, maps, params.greedy,
                                     window_offsets(params.greedy.window), frame.shape[1::-1])
        inside = fixed.iterations_inside(points) > 0
        samples = []
        for _ in range(repeats):
            started = time.perf_counter()
            greedy._greedy_step(points, batch, fixed, inside)
            samples.append(time.perf_counter() - started)
        costs.append((len(points), float(np.median(samples)) * 1e6))
    return costs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=35, help='frames per sequence')
    parser.add_argument('--kernel', choices=('numpy', 'numba'), default='numpy',
                        help='what runs the greedy fit (default: numpy, the reference)')
    args = parser.parse_args()
    cv2.setNumThreads(1)
    options = argparse.Namespace(frames=args.frames, size=(640, 480))
    sequences = compare_peers.sequences_for(options)
    for cold in (False, True):
        print_table(run(sequences, cold, args.kernel),
                    'cold (after the plain loop, as in compare_peers)'
                    if cold else 'warm (the tracker alone)')
    costs = step_cost_by_points(sequences[-1])  # the L-shape: the most points
    print('one greedy step, warm, by the points of the snake: '
          + ', '.join(f'{count} points {us:.0f} us' for count, us in costs)
          + f' ({costs[-1][1] / costs[0][1]:.0%} of the time for '
          f'{costs[-1][0] / costs[0][0]:.0%} of the points)')


if __name__ == '__main__':
    main()
