"""Automatic initialisation: the outline of the largest region of an object's colour."""

from __future__ import annotations

import cv2
import numpy as np

from grasp_vision_snakes.colour_model import HsvRange
from grasp_vision_snakes.features import object_mask
from grasp_vision_snakes.geometry import Points, object_on_left, resample_evenly


def polygon_from_colour(
    rgb: np.ndarray,
    colour: HsvRange,
    spacing_px: float = 8.0,
    min_area_px: float = 30.0,
    max_points: int = 200,
    cleaning_px: int = 2,
) -> Points | None:
    """Outline of the largest connected region of ``colour``, or None when there is none.

    The mask is opened and closed by ``cleaning_px`` (noise specks and specular holes), the
    region's outer contour resampled to one point every ``spacing_px`` (at least 8 points),
    in the tracker's winding.
    """
    mask = object_mask(rgb, colour, closing_px=cleaning_px)
    if cleaning_px > 0:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * cleaning_px + 1,) * 2)
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count <= 1:
        return None
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[largest, cv2.CC_STAT_AREA] < min_area_px:
        return None
    region = np.where(labels == largest, 255, 0).astype(np.uint8)
    contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outline = max(contours, key=cv2.contourArea)[:, 0, :].astype(np.float64)
    perimeter = cv2.arcLength(outline.astype(np.float32), closed=True)
    count = int(np.clip(round(perimeter / spacing_px), 8, max_points))
    if len(outline) < 3:
        return None
    return object_on_left(resample_evenly(outline, count))
