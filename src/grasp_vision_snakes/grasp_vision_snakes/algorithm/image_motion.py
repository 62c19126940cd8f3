"""The object's motion between two frames, measured in the image: a similarity transform.

Before the greedy fit, the contour is moved with its object (Bibby & Reid's rigid step before
the shape update): corners inside the object (``cv2.goodFeaturesToTrack`` on the previous
frame, within the contour shrunk a little, so that the background does not vote) are followed
into the new frame by pyramidal Lucas–Kanade (``cv2.calcOpticalFlowPyrLK``), tracked back
again to drop the tracks whose forward–backward error is large, and a similarity (rotation,
uniform scale, translation) is fitted to the rest with RANSAC
(``cv2.estimateAffinePartial2D``). Work is done on a crop around the contour only.
When too few tracks survive, or the fit is implausible, there is no measurement and the
tracker falls back to its velocity prediction.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from grasp_common.polygons import Points
from grasp_vision_snakes.algorithm.colour_model import polygon_mask


@dataclass(frozen=True)
class MotionParameters:
    max_corners: int = 80
    min_tracks: int = 8  # surviving tracks needed for a measurement
    max_forward_backward_px: float = 1.0
    ransac_threshold_px: float = 2.0
    min_inlier_share: float = 0.5
    max_scale_step: float = 1.25  # a frame's scale change beyond this (or its inverse) is refused
    max_rotation_degrees: float = 20.0  # per frame
    window_px: int = 15  # Lucas–Kanade window
    pyramid_levels: int = 3
    search_px: int = 48  # the crop reaches this far beyond the contour (the largest motion)
    detail_px: float = 100.0  # objects larger than this are followed on a half-size image


@dataclass(frozen=True)
class MotionEstimate:
    """x' = A·x + t for a point x of the previous frame (image coordinates)."""

    matrix: np.ndarray  # (2, 3)
    tracks: int  # tracks that survived the forward–backward check
    inliers: int  # of those, RANSAC's inliers

    def apply(self, points: Points) -> Points:
        return points @ self.matrix[:, :2].T + self.matrix[:, 2]

    @property
    def scale(self) -> float:
        return float(np.sqrt(abs(np.linalg.det(self.matrix[:, :2]))))


def to_gray(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)


def estimate_motion(previous_gray: np.ndarray, gray: np.ndarray, polygon: Points,
                    params: MotionParameters = MotionParameters(),
                    exclude: np.ndarray | None = None) -> MotionEstimate | None:
    """The similarity that carries the object inside ``polygon`` from one frame to the next.

    ``previous_gray`` and ``gray`` are whole (H, W) uint8 frames; ``exclude`` (uint8, 255 =
    another object in front) keeps corners off pixels that are not this object's. None when
    there is no trustworthy measurement.
    """
    height, width = gray.shape
    low = np.floor(polygon.min(axis=0)).astype(int) - params.search_px
    high = np.ceil(polygon.max(axis=0)).astype(int) + params.search_px + 1
    x0, y0 = max(int(low[0]), 0), max(int(low[1]), 0)
    x1, y1 = min(int(high[0]), width), min(int(high[1]), height)
    if x1 - x0 < 8 or y1 - y0 < 8:
        return None
    before = previous_gray[y0:y1, x0:x1]
    after = gray[y0:y1, x0:x1]
    inside = polygon_mask(before.shape, polygon, (x0, y0))
    size = float(np.sqrt(max(cv2.countNonZero(inside), 1)))
    factor = 1.0
    if size > params.detail_px:  # a large object has its texture at a coarser scale too
        factor = 0.5
        before, after = cv2.pyrDown(before), cv2.pyrDown(after)
        inside = cv2.resize(inside, (before.shape[1], before.shape[0]),
                            interpolation=cv2.INTER_NEAREST)
        size *= factor
    shrink = int(min(max(size / 12, 1), 6))
    core = cv2.erode(inside, np.ones((2 * shrink + 1,) * 2, np.uint8))
    if cv2.countNonZero(core) < 30:
        core = inside
    if exclude is not None:
        cut = exclude[y0:y1, x0:x1]
        if factor != 1.0:
            cut = cv2.resize(cut, (core.shape[1], core.shape[0]), interpolation=cv2.INTER_NEAREST)
        core = cv2.bitwise_and(core, cv2.bitwise_not(cut))
    spacing = max(3, int(size / 10))
    corners = cv2.goodFeaturesToTrack(before, params.max_corners, 0.01, spacing, mask=core,
                                      blockSize=5)
    if corners is None or len(corners) < params.min_tracks:
        return None
    window = (params.window_px, params.window_px)
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 20, 0.03)
    forward, found, _ = cv2.calcOpticalFlowPyrLK(before, after, corners, None, winSize=window,
                                                 maxLevel=params.pyramid_levels,
                                                 criteria=criteria)
    back, found_back, _ = cv2.calcOpticalFlowPyrLK(after, before, forward, None, winSize=window,
                                                   maxLevel=params.pyramid_levels,
                                                   criteria=criteria)
    error = np.linalg.norm((back - corners).reshape(-1, 2), axis=1)
    good = (found.ravel() == 1) & (found_back.ravel() == 1) & \
        (error < params.max_forward_backward_px)
    if np.count_nonzero(good) < params.min_tracks:
        return None
    source = corners.reshape(-1, 2)[good] / factor + (x0, y0)
    target = forward.reshape(-1, 2)[good] / factor + (x0, y0)
    matrix, inlier_flags = cv2.estimateAffinePartial2D(
        source, target, method=cv2.RANSAC,
        ransacReprojThreshold=params.ransac_threshold_px / factor,
        maxIters=200, confidence=0.99)
    if matrix is None:
        return None
    inliers = int(np.count_nonzero(inlier_flags))
    tracks = int(np.count_nonzero(good))
    if inliers < params.min_tracks or inliers < params.min_inlier_share * tracks:
        return None
    estimate = MotionEstimate(matrix, tracks, inliers)
    rotation = np.degrees(np.arctan2(matrix[1, 0], matrix[0, 0]))
    if not (1 / params.max_scale_step <= estimate.scale <= params.max_scale_step) or \
            abs(rotation) > params.max_rotation_degrees:
        return None
    return estimate


def mean_shift(posterior: np.ndarray, window: tuple[int, int, int, int],
               max_iterations: int = 5, min_mass: float = 0.3) -> np.ndarray | None:
    """Translation (dx, dy) that centres ``window`` on the posterior's mass (mean shift).

    Comaniciu & Meer's mean shift as OpenCV's CamShift uses it on a back-projection: the
    window (x, y, width, height, in ``posterior``'s pixels) moves to the centroid of the
    posterior inside it until it stays. For objects Lucas–Kanade cannot follow (small,
    blurred, without corners), whose colour the posterior still tells from the background.
    None when the window holds less than ``min_mass`` × its area of posterior (the object is
    not there) or the map is empty.
    """
    weights = posterior.astype(np.float32) / 255.0 if posterior.dtype == np.uint8 \
        else posterior.astype(np.float32)
    weights[weights <= 128 / 255] = 0  # only object-like pixels pull (1/2: unknown colour)
    height, width = weights.shape
    x, y, w, h = window
    if w < 2 or h < 2:
        return None
    start = np.array([x, y], float)
    position = start.copy()
    for _ in range(max_iterations):
        x0, y0 = (int(v) for v in np.rint(position))
        cx0, cy0 = max(x0, 0), max(y0, 0)
        cx1, cy1 = min(x0 + w, width), min(y0 + h, height)
        if cx1 - cx0 < 2 or cy1 - cy0 < 2:
            return None
        patch = weights[cy0:cy1, cx0:cx1]
        moments = cv2.moments(patch)
        if moments['m00'] < min_mass * w * h:
            return None
        centre = np.array([cx0 + moments['m10'] / moments['m00'],
                           cy0 + moments['m01'] / moments['m00']])
        step = centre - position - np.array([w / 2, h / 2])
        position += step
        if np.abs(step).max() < 0.5:
            break
    return position - start
