"""Plane geometry of snake polygons (pixels, x right, y down), vectorised with numpy.

The supervisor needs three things from a snake: where it is (centroid), how far it is from
another snake (the same collision distance the contact monitor publishes, used when a
``/contacts`` entry is missing) and in which direction the gap closes (closest points).
"""

from __future__ import annotations

import numpy as np


def as_polygon(points) -> np.ndarray:
    """An (N, 2) float array of a polygon; raises ``ValueError`` if it is not one."""
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] < 3:
        raise ValueError(f'a polygon needs at least 3 (x, y) points, got shape {array.shape}')
    if not np.all(np.isfinite(array)):
        raise ValueError('polygon has NaN or infinite coordinates')
    return array


def centroid(polygon: np.ndarray) -> np.ndarray:
    """Area centroid (shoelace); the vertex mean for a degenerate (zero-area) polygon."""
    x, y = polygon[:, 0], polygon[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area2 = cross.sum()
    if abs(area2) < 1e-9:
        return polygon.mean(axis=0)
    cx = ((x + xn) * cross).sum() / (3.0 * area2)
    cy = ((y + yn) * cross).sum() / (3.0 * area2)
    return np.array([cx, cy])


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


def _inside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test for every point."""
    a, b = _edges(polygon)
    px, py = points[:, 0][:, None], points[:, 1][:, None]
    ax, ay, bx, by = a[:, 0][None], a[:, 1][None], b[:, 0][None], b[:, 1][None]
    straddles = (ay > py) != (by > py)
    with np.errstate(divide='ignore', invalid='ignore'):
        x_cross = ax + (py - ay) * (bx - ax) / (by - ay)
    crossings = straddles & (px < x_cross)
    return (crossings.sum(axis=1) % 2) == 1


def _segments_cross(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether any edge of polygon ``a`` properly crosses an edge of polygon ``b``."""
    p, p2 = _edges(a)
    q, q2 = _edges(b)
    r = (p2 - p)[:, None, :]
    s = (q2 - q)[None, :, :]
    qp = q[None, :, :] - p[:, None, :]
    denom = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]) / denom
        u = (qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]) / denom
    hit = (np.abs(denom) > 1e-12) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    return bool(hit.any())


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
    if _inside(a, b).any() or _inside(b, a).any() or _segments_cross(a, b):
        distance = 0.0
    return float(distance), np.array(on_a, dtype=float), np.array(on_b, dtype=float)


def polygon_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance between two polygons' outlines, 0 if they touch or overlap."""
    return closest_points(a, b)[0]


def direction_towards(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unit vector along which ``a`` must move to close its gap to ``b``.

    The closest points give the gap's direction; when the snakes already touch, the
    centroid-to-centroid direction is the best guess left.
    """
    distance, on_a, on_b = closest_points(a, b)
    vector = on_b - on_a if distance > 1e-6 else centroid(b) - centroid(a)
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 1e-9 else np.zeros(2)
