"""Plane geometry of snake polygons (pixels, x right, y down), vectorised with numpy.

The supervisor needs three things from a snake: where it is (centroid), how far it is from
another snake (the very collision distance the contact monitor publishes, used when a
``/contacts`` entry is missing: one implementation, in grasp_vision_snakes) and in which
direction the gap closes (closest points, here).
"""

from __future__ import annotations

import numpy as np

from grasp_vision_snakes.collision import polygons_overlap
from grasp_vision_snakes.collision import snake_distance as polygon_distance
from grasp_vision_snakes.geometry import as_polygon, centroid

__all__ = ['as_polygon', 'centroid', 'closest_points', 'direction_towards', 'polygon_distance']


def _edges(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return polygon, np.roll(polygon, -1, axis=0)


def _points_to_segments(points: np.ndarray, starts: np.ndarray, ends: np.ndarray):
    """Distances (P, S) of every point to every segment, and the closest point on each."""
    d = ends - starts  # (S, 2)
    length2 = np.maximum((d * d).sum(axis=1), 1e-12)  # (S,)
    rel = points[:, None, :] - starts[None, :, :]  # (P, S, 2)
    t = np.clip((rel * d[None]).sum(axis=2) / length2[None], 0.0, 1.0)  # (P, S)
    foot = starts[None] + t[..., None] * d[None]  # (P, S, 2)
    dist = np.linalg.norm(points[:, None, :] - foot, axis=2)
    return dist, foot


def closest_points(a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(distance, point on a, point on b); distance 0 when the polygons touch or overlap."""
    dist_ab, foot_ab = _points_to_segments(a, *_edges(b))
    dist_ba, foot_ba = _points_to_segments(b, *_edges(a))
    i, j = np.unravel_index(np.argmin(dist_ab), dist_ab.shape)
    k, m = np.unravel_index(np.argmin(dist_ba), dist_ba.shape)
    if dist_ab[i, j] <= dist_ba[k, m]:
        distance, on_a, on_b = dist_ab[i, j], a[i], foot_ab[i, j]
    else:
        distance, on_a, on_b = dist_ba[k, m], foot_ba[k, m], b[k]
    if polygons_overlap(a, b):
        distance = 0.0
    return float(distance), np.array(on_a, dtype=float), np.array(on_b, dtype=float)


def direction_towards(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unit vector along which ``a`` must move to close its gap to ``b``.

    The closest points give the gap's direction; when the snakes already touch, the
    centroid-to-centroid direction is the best guess left.
    """
    distance, on_a, on_b = closest_points(a, b)
    vector = on_b - on_a if distance > 1e-6 else centroid(b) - centroid(a)
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 1e-9 else np.zeros(2)
