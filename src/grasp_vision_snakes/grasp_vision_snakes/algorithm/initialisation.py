"""Automatic initialisation: the outline of the largest region of an object's colour, and
the search for a lost object on its posterior map near where it was last seen."""

from __future__ import annotations

import cv2
import numpy as np

from grasp_common.polygons import Points, object_on_left, object_size
from grasp_vision_snakes.algorithm.appearance import HistogramAppearance, object_like, smoothed
from grasp_vision_snakes.algorithm.colour_model import HsvRange
from grasp_vision_snakes.algorithm.features import object_mask
from grasp_vision_snakes.algorithm.geometry import resample_evenly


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
    return _outline_of(labels == largest, spacing_px, max_points)


def _outline_of(region: np.ndarray, spacing_px: float, max_points: int,
                offset: tuple[int, int] = (0, 0)) -> Points | None:
    """The outer contour of a bool region, one point every ``spacing_px`` (8 to
    ``max_points`` points), in image coordinates (``offset``: the region's origin), in the
    tracker's winding; None when it has fewer than 3 pixels of contour."""
    contours, _ = cv2.findContours(region.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    outline = max(contours, key=cv2.contourArea)[:, 0, :].astype(np.float64)
    if len(outline) < 3:
        return None
    perimeter = cv2.arcLength(outline.astype(np.float32), closed=True)
    count = int(np.clip(round(perimeter / spacing_px), 8, max_points))
    return object_on_left(resample_evenly(outline + np.array(offset, float), count))


def polygon_from_posterior(
    rgb: np.ndarray,
    model: HistogramAppearance,
    last_seen: Points,
    radius_factor: float = 2.0,
    spacing_px: float = 8.0,
    min_area_px: float = 30.0,
    expected_area: float = 0.0,
    max_points: int = 200,
) -> Points | None:
    """A lost object searched again near where it was last seen, on its posterior map.

    The search region is ``last_seen``'s bounding box grown by ``radius_factor`` × the
    object's size. The regions where P(object | colour) > 1/2 (opened and closed by 2 px)
    that are at least a fifth of ``expected_area`` compete; the one whose area is nearest the
    expected one and whose centre is nearest the last one wins (each as a ratio, multiplied).
    None when no region qualifies.
    """
    height, width = rgb.shape[:2]
    low, high = last_seen.min(axis=0), last_seen.max(axis=0)
    size = object_size(last_seen)
    grow = int(radius_factor * size) + 1
    x0, y0 = max(int(low[0]) - grow, 0), max(int(low[1]) - grow, 0)
    x1, y1 = min(int(high[0]) + grow + 1, width), min(int(high[1]) + grow + 1, height)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    mask = object_like(smoothed(model.posterior(np.ascontiguousarray(rgb[y0:y1, x0:x1]))))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    mask = cv2.morphologyEx(cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel), cv2.MORPH_CLOSE,
                            kernel)
    count, labels, stats, centres = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count <= 1:
        return None
    areas = stats[1:, cv2.CC_STAT_AREA].astype(float)
    expected = max(expected_area, min_area_px)
    qualifies = areas >= max(min_area_px, expected / 5)
    if not qualifies.any():
        return None
    last_centre = (low + high) / 2 - (x0, y0)
    distance = np.linalg.norm(centres[1:] - last_centre, axis=1) / size
    area_ratio = np.maximum(areas / expected, expected / areas)
    score = np.where(qualifies, area_ratio * (1 + distance), np.inf)
    chosen = 1 + int(np.argmin(score))
    return _outline_of(labels == chosen, spacing_px, max_points, (x0, y0))
