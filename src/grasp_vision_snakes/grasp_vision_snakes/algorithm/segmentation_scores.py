"""How well a tracked outline matches the truth: the DAVIS measures J and F against a mask,
and against a true outline the intersection over union and the boundary distance.

Region similarity J is the intersection over union of the two masks; contour accuracy F is
the F-measure of the two boundaries, each boundary pixel matched when the other boundary lies
within a tolerance of 0.8 % of the image diagonal (Perazzi et al., "A Benchmark Dataset and
Evaluation Methodology for Video Object Segmentation", CVPR 2016, section 4; the tolerance and
the boundary map of their evaluation code). Both are 1 when both masks are empty, 0 when one
is. A sequence is scored as DAVIS scores it: the mean over its frames, leaving out the first
(given) and the last.
"""

from __future__ import annotations

import cv2
import numpy as np

from grasp_common.collision import point_to_segment_distances
from grasp_common.polygons import supersampled_mask
from grasp_vision_snakes.algorithm.colour_model import polygon_mask

#: DAVIS's boundary tolerance, as a share of the image diagonal.
BOUNDARY_TOLERANCE = 0.008


def polygon_to_mask(polygon: np.ndarray | None, shape: tuple[int, int]) -> np.ndarray:
    """bool mask (height, width) of the pixels whose centres ``polygon`` encloses (None: none)."""
    if polygon is None or len(polygon) < 3:
        return np.zeros(shape, bool)
    return polygon_mask(shape, np.asarray(polygon, float)) > 0


def region_similarity(predicted: np.ndarray, truth: np.ndarray) -> float:
    """J: |P ∩ T| / |P ∪ T| of two bool masks; 1 when both are empty."""
    union = np.count_nonzero(predicted | truth)
    if union == 0:
        return 1.0
    return np.count_nonzero(predicted & truth) / union


def boundary_map(mask: np.ndarray) -> np.ndarray:
    """bool map of the mask's boundary: its pixels with a 4-neighbour outside it (or the image)."""
    mask = mask.astype(np.uint8)
    eroded = cv2.erode(mask, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT,
                       borderValue=0)
    return (mask > 0) & (eroded == 0)


def contour_accuracy(predicted: np.ndarray, truth: np.ndarray,
                     tolerance: float = BOUNDARY_TOLERANCE) -> float:
    """F: the boundary F-measure 2PR / (P + R), boundaries matched within the tolerance."""
    height, width = truth.shape
    radius = max(1, int(np.ceil(tolerance * np.hypot(height, width))))
    predicted_edge, true_edge = boundary_map(predicted), boundary_map(truth)
    predicted_count, true_count = np.count_nonzero(predicted_edge), np.count_nonzero(true_edge)
    if predicted_count == 0 and true_count == 0:
        return 1.0
    if predicted_count == 0 or true_count == 0:
        return 0.0
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1,) * 2)
    near_truth = cv2.dilate(true_edge.astype(np.uint8), disc) > 0
    near_predicted = cv2.dilate(predicted_edge.astype(np.uint8), disc) > 0
    precision = np.count_nonzero(predicted_edge & near_truth) / predicted_count
    recall = np.count_nonzero(true_edge & near_predicted) / true_count
    if precision + recall == 0:
        return 0.0
    return 2 * precision * recall / (precision + recall)


def sequence_mean(per_frame: list[float]) -> float:
    """DAVIS's sequence score: the mean without the first and the last frame (all if ≤ 2)."""
    kept = per_frame[1:-1] if len(per_frame) > 2 else per_frame
    return float(np.mean(kept)) if kept else float('nan')


def polygon_from_mask(mask: np.ndarray, spacing_px: float = 8.0) -> np.ndarray | None:
    """The outline of the mask's largest region as a polygon with about ``spacing_px``
    between points (None when the mask is empty): how a benchmark starts a tracker."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    largest = max(contours, key=cv2.contourArea)[:, 0, :].astype(float)
    if len(largest) < 3:
        return None
    step = max(1, round(spacing_px))
    return largest[::step] if len(largest) >= 3 * step else largest


def iou(polygon_a: np.ndarray, b: np.ndarray, shape: tuple[int, int],
        supersample: int = 4) -> float:
    """Intersection over union of polygon ``polygon_a`` and ``b`` on an image of ``shape`` (h, w).

    ``b`` is either a second polygon ((N, 2) float points; both are then rasterised on a
    ``supersample``-times finer grid) or a bool or uint8 mask of ``shape`` (nonzero = inside;
    ``polygon_a`` is then rasterised at pixel resolution, a pixel inside when its centre is).
    """
    b = np.asarray(b)
    if b.shape == tuple(shape) and b.dtype in (np.bool_, np.uint8):
        first = supersampled_mask(polygon_a, shape, 1)
        second = b > 0
    else:
        fine = (shape[0] * supersample, shape[1] * supersample)
        first = supersampled_mask(polygon_a, fine, supersample)
        second = supersampled_mask(b, fine, supersample)
    union = np.count_nonzero(first | second)
    return np.count_nonzero(first & second) / union if union else 0.0


def boundary_distances(points: np.ndarray, true_outline: np.ndarray) -> np.ndarray:
    """(M,) distance from each of ``points`` to the closed polygon ``true_outline``.

    The distance to the nearest point of any of its segments (not just of its vertices).
    """
    outline = np.asarray(true_outline, float)
    return point_to_segment_distances(np.asarray(points, float), outline).min(axis=1)


def mean_boundary_distance(polygon: np.ndarray, true_outline: np.ndarray) -> float:
    """Mean over the points of ``polygon`` (a snake) of their distance to ``true_outline``."""
    return float(boundary_distances(polygon, true_outline).mean())
