"""A finger as the camera sees it: its 3-D centre line projected, and the tube's silhouette.

The finger hangs straight down from the palm at rest. Its cross-section is turned about its
axis by ``mount_angle`` (chamber a's direction, measured from image +X towards the camera),
so a bending direction φ in the finger's frame points along φ + mount_angle in the world's
X–depth plane. The camera projects orthographically, so only X and Y reach the image.

The silhouette of a round tube of radius R around a centre line is the set of points within
R of it. When the projected centre line runs monotonically down the image (bending angle at
most 90°, which :mod:`scenario` enforces), each image row cuts that set in one interval;
the outline is then the left ends of the rows going down and the right ends coming back
up. Rows are 1 px apart, denser near the lowest point for the round tip, and the outline is
simplified to within ``tolerance_px``: physics, rendering and ground truth all use this one
polygon, so contact in the physics is contact in the image.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from fma_sim_camera.kinematics import FingerPose, backbone

#: Rows of the silhouette added near its lowest point (for the round tip).
_CAP_ROWS = 10
#: Their heights above the lowest point, in radii.
_CAP_SHAPE = 1.0 - np.cos(np.linspace(0.0, 0.5 * math.pi, _CAP_ROWS))


def centre_line_world(pose: FingerPose, mount_angle: float, samples: int) -> np.ndarray:
    """Centre line relative to the base in world axes (X right, Y up, D towards camera), m."""
    local = backbone(pose, samples)
    c, s = math.cos(mount_angle), math.sin(mount_angle)
    x = c * local[:, 0] - s * local[:, 1]
    depth = s * local[:, 0] + c * local[:, 1]
    return np.column_stack((x, -local[:, 2], depth))


def silhouette(centre_px: np.ndarray, radius_px: float, tolerance_px: float = 0.1) -> np.ndarray:
    """Outline of the tube around ``centre_px`` (N×2, base first), cut flat at the base row.

    Returns an (M, 2) polygon in the package's winding (object on the left, see
    :mod:`geometry`): down the left side, round the tip, up the right side.
    """
    c = np.asarray(centre_px, dtype=float)
    cx = np.ascontiguousarray(c[:, 0])
    cy = np.ascontiguousarray(c[:, 1])
    top = cy[0]
    lowest = int(np.argmax(cy))
    bottom = cy[lowest] + radius_px
    cap = bottom - radius_px * _CAP_SHAPE
    rows = np.sort(np.concatenate((np.arange(top, bottom, 1.0), cap[cap > top], [bottom])))
    rows = rows[np.concatenate(([True], rows[1:] != rows[:-1]))]  # np.unique, faster
    # Only centre points within R of a row matter; y runs monotonically down the centre
    # line, so they form one window of indices per row. (Arrays are window × rows: numpy
    # reduces much faster across the long axis.)
    y = np.maximum.accumulate(cy)
    first = np.searchsorted(y, rows - radius_px, side='left')
    last = np.searchsorted(y, rows + radius_px, side='right')
    window = max(int((last - first).max()), 1)
    index = first + np.arange(window)[:, None]
    valid = index < last
    np.minimum(index, len(c) - 1, out=index)
    dy = rows - cy.take(index)
    inside = valid & (np.abs(dy) <= radius_px)
    half = np.sqrt(np.maximum(radius_px * radius_px - dy * dy, 0.0))
    half[~inside] = -np.inf  # then x − half is +inf and x + half −inf: out of min and max
    x = cx.take(index)
    left = (x - half).min(axis=0)
    right = (x + half).max(axis=0)
    # The lowest row touches the tube in one point: its two ends coincide.
    left[-1] = right[-1] = cx[lowest]
    outline = np.empty((2 * len(rows) - 1, 2))
    outline[:len(rows), 0] = left
    outline[:len(rows), 1] = rows
    outline[len(rows):, 0] = right[-2::-1]
    outline[len(rows):, 1] = rows[-2::-1]
    if tolerance_px > 0.0:
        # OpenCV simplifies in float32; keep the float64 originals of the vertices it kept,
        # so that polygons at other arm heights stay exact translations of each other.
        rounded = outline.astype(np.float32)
        kept = cv2.approxPolyDP(rounded.reshape(-1, 1, 2), tolerance_px, True).reshape(-1, 2)
        if len(kept) >= 3:
            outline = outline[_first_indices(rounded, np.ascontiguousarray(kept))]
    return outline


def _first_indices(points: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Sorted unique indices of the first row of ``points`` equal to each row of ``wanted``.

    Rows of two float32 are compared as one 64-bit word (a sort and a binary search
    instead of comparing every pair).
    """
    keys = points.view(np.uint64).ravel()
    order = np.argsort(keys, kind='stable')
    found = order[np.searchsorted(keys[order], wanted.view(np.uint64).ravel())]
    return np.unique(found)
