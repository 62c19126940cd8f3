"""How well a tracked outline matches a true object mask: the DAVIS measures J and F.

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

from grasp_vision_snakes.colour_model import polygon_mask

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
