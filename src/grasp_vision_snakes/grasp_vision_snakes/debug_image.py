"""The frame with every snake drawn on it, for the /snakes/debug_image stream."""

from __future__ import annotations

import cv2
import numpy as np

from grasp_vision_snakes.algorithm.track_status import TrackLevel
from grasp_vision_snakes.algorithm.tracker import ObjectResult

_PALETTE = [(255, 255, 255), (255, 255, 0), (0, 255, 255), (255, 0, 255), (255, 128, 0),
            (128, 255, 0), (0, 128, 255)]
_LEVEL_MARK = {TrackLevel.OK: 'ok', TrackLevel.WARN: 'degraded', TrackLevel.ERROR: 'LOST'}


def draw_snakes(rgb: np.ndarray, results: list[ObjectResult]) -> np.ndarray:
    """A copy of ``rgb`` with each snake's contour, points and name; lost objects listed."""
    canvas = rgb.copy()
    for index, result in enumerate(results):
        colour = _PALETTE[index % len(_PALETTE)]
        label = f'{result.name}: {_LEVEL_MARK[result.level]}'
        if result.polygon is None:
            cv2.putText(canvas, label, (8, 18 + 16 * index), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                        colour, 1, cv2.LINE_AA)
            continue
        points = np.round(result.polygon * 16).astype(np.int32)
        cv2.polylines(canvas, [points], True, colour, 1, cv2.LINE_AA, shift=4)
        for x, y in np.round(result.polygon).astype(int):
            cv2.circle(canvas, (int(x), int(y)), 1, colour, -1)
        x, y = np.round(result.polygon.min(axis=0)).astype(int)
        cv2.putText(canvas, label, (int(x), max(int(y) - 4, 10)), cv2.FONT_HERSHEY_SIMPLEX,
                    0.4, colour, 1, cv2.LINE_AA)
    return canvas
