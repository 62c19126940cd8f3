#!/usr/bin/env python3
"""Which colour space and bins tell an object from its surroundings best, on real video.

    source tools/env.sh && python bench/colour_spaces.py --data DIR [--sequences a b ...]

DIR is in the DAVIS layout (as for real_video.py). For each colour space and bin count, the
histogram appearance (``grasp_vision_snakes.algorithm.appearance``, its own code with its two module
settings, ``BINS`` and ``to_model_space``, swapped for the run) learns from the first frame's
mask, and on frames 5 and 15 the pixels with P(object | colour) > ½ are compared with the true
mask in a box 40 px around it (IoU). Printed: per sequence and the mean. The tracker uses the
best of this table (HSV, 16³ bins).
"""

from __future__ import annotations

import argparse
from contextlib import contextmanager
from pathlib import Path
import sys

import cv2
import numpy as np

from grasp_vision_snakes.algorithm import appearance
from grasp_vision_snakes.algorithm.segmentation_scores import polygon_from_mask

sys.path.insert(0, str(Path(__file__).resolve().parent))

from real_video import DataError, find_sequences

SPACES = {
    'rgb': None,
    'hsv': cv2.COLOR_RGB2HSV_FULL,
    'ycrcb': cv2.COLOR_RGB2YCrCb,
    'lab': cv2.COLOR_RGB2Lab,
}
BIN_CHOICES = [(8, 24, 24), (12, 12, 12), (16, 16, 16), (32, 32, 32)]
TEST_FRAMES = (5, 15)
BOX_PX = 40


@contextmanager
def colour_model(code: int | None, bins: tuple[int, int, int]):
    """The appearance module with another colour space and bin count, for the block."""
    saved = appearance.BINS, appearance.to_model_space
    appearance.BINS = bins
    appearance.to_model_space = (lambda rgb: rgb) if code is None else \
        (lambda rgb: cv2.cvtColor(rgb, code))
    try:
        yield
    finally:
        appearance.BINS, appearance.to_model_space = saved


def separation(sequence) -> float:
    """Mean IoU of P > ½ with the true mask, near the object, on the test frames."""
    model = appearance.HistogramAppearance.learn(sequence.frame(0),
                                                 polygon_from_mask(sequence.mask(0)))
    scores = []
    for index in TEST_FRAMES:
        index = min(index, len(sequence.frames) - 1)
        truth = sequence.mask(index)
        rows, columns = np.nonzero(truth)
        if len(rows) == 0:
            continue
        y0, x0 = max(rows.min() - BOX_PX, 0), max(columns.min() - BOX_PX, 0)
        y1, x1 = rows.max() + BOX_PX, columns.max() + BOX_PX
        crop = np.ascontiguousarray(sequence.frame(index)[y0:y1, x0:x1])
        predicted = model.posterior(crop) > appearance.OBJECT_LIKE
        near = truth[y0:y1, x0:x1]
        scores.append((predicted & near).sum() / max((predicted | near).sum(), 1))
    return float(np.mean(scores)) if scores else float('nan')


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--data', type=Path, required=True, help='a folder in the DAVIS layout')
    parser.add_argument('--sequences', nargs='*', help='default: every sequence in DATA')
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    try:
        sequences = find_sequences(args.data, args.sequences)
    except DataError as error:
        print(f'colour_spaces: {error}', file=sys.stderr)
        return 2
    print(f'{"space":6s} {"bins":12s} ' + ' '.join(f'{s.name[-9:]:>9s}' for s in sequences)
          + '      mean')
    for name, code in SPACES.items():
        for bins in BIN_CHOICES:
            with colour_model(code, bins):
                scores = [separation(s) for s in sequences]
            print(f'{name:6s} {"x".join(map(str, bins)):12s} '
                  + ' '.join(f'{v:9.2f}' for v in scores) + f'  {np.mean(scores):8.3f}',
                  flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
