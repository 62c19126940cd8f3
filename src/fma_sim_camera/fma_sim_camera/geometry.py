"""Polygons in image coordinates (x right, y down, pixels): winding, overlap, distance.

Winding convention of every polygon this package produces: the paper's, *object on the left
of the direction of travel* as seen on the screen (y down). On the screen that is
counter-clockwise; in numbers, the shoelace sum Σ (xᵢ·yᵢ₊₁ − xᵢ₊₁·yᵢ) over the raw pixel
coordinates is **negative** (it would be positive in a y-up frame). :func:`signed_area`
returns that sum / 2, so a polygon of ours has ``signed_area(p) < 0``.

Polygons are (N, 2) float arrays, closed implicitly (the first point is not repeated).
Pure numpy, vectorised over all edge pairs: the polygons here have at most a few hundred
points.
"""

from __future__ import annotations

import numpy as np


def signed_area(polygon: np.ndarray) -> float:
    """Half the shoelace sum over raw (x, y-down) coordinates: < 0 for our winding."""
    p = np.asarray(polygon, dtype=float)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def object_on_left(polygon: np.ndarray) -> np.ndarray:
    """``polygon`` in the package's winding (object on the left, screen counter-clockwise)."""
    p = np.asarray(polygon, dtype=float)
    return p if signed_area(p) <= 0.0 else p[::-1].copy()


def bounding_box(polygon: np.ndarray) -> tuple[float, float, float, float]:
    """(x_min, y_min, x_max, y_max)."""
    p = np.asarray(polygon, dtype=float)
    lo, hi = p.min(axis=0), p.max(axis=0)
    return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def boxes_apart(a: tuple[float, ...], b: tuple[float, ...], margin: float = 0.0) -> bool:
    """True when two bounding boxes are more than ``margin`` apart."""
    return (a[2] + margin < b[0] or b[2] + margin < a[0]
            or a[3] + margin < b[1] or b[3] + margin < a[1])


def _edges(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(polygon, dtype=float)
    return p, np.roll(p, -1, axis=0)


def points_inside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Crossing-number test of each point against ``polygon`` (boolean per point)."""
    pts = np.asarray(points, dtype=float)
    start, end = _edges(polygon)
    px = pts[:, 0:1]
    py = pts[:, 1:2]
    y0, y1 = start[None, :, 1], end[None, :, 1]
    x0, x1 = start[None, :, 0], end[None, :, 0]
    straddles = (y0 > py) != (y1 > py)
    with np.errstate(divide='ignore', invalid='ignore'):
        x_cross = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
    crossings = straddles & (px < x_cross)
    return (np.count_nonzero(crossings, axis=1) % 2) == 1


def edges_intersect(a: np.ndarray, b: np.ndarray) -> bool:
    """True when any edge of polygon ``a`` meets any edge of ``b`` (touching counts).

    The orientation tests of every edge pair, on (edges of a) × (edges of b) arrays of x
    and y apart (numpy is slow on a last axis of two).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a_next = np.concatenate((a[1:], a[:1]))
    b_next = np.concatenate((b[1:], b[:1]))
    ax0, ay0 = a[:, 0:1], a[:, 1:2]
    ax1, ay1 = a_next[:, 0:1], a_next[:, 1:2]
    bx0, by0 = b[:, 0], b[:, 1]
    bx1, by1 = b_next[:, 0], b_next[:, 1]
    dax, day = ax1 - ax0, ay1 - ay0
    dbx, dby = bx1 - bx0, by1 - by0
    # Side of b's ends from edge a (d1, d2) and of a's ends from edge b (d3, d4).
    d1 = dax * (by0 - ay0) - day * (bx0 - ax0)
    d2 = dax * (by1 - ay0) - day * (bx1 - ax0)
    d3 = dbx * (ay0 - by0) - dby * (ax0 - bx0)
    d4 = dbx * (ay1 - by0) - dby * (ax1 - bx0)
    proper = (d1 * d2 <= 0.0) & (d3 * d4 <= 0.0)
    if not proper.any():
        return False
    # Collinear pairs pass the sign test without touching: require overlapping extents.
    collinear = (d1 == 0.0) & (d2 == 0.0)
    if np.any(proper & collinear):
        extents = ((np.minimum(ax0, ax1) <= np.maximum(bx0, bx1))
                   & (np.minimum(bx0, bx1) <= np.maximum(ax0, ax1))
                   & (np.minimum(ay0, ay1) <= np.maximum(by0, by1))
                   & (np.minimum(by0, by1) <= np.maximum(ay0, ay1)))
        proper = proper & (~collinear | extents)
    return bool(np.any(proper))


def polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """True when the two polygons share any point (edges touching or crossing, or nesting)."""
    if boxes_apart(bounding_box(a), bounding_box(b)):
        return False
    if edges_intersect(a, b):
        return True
    return bool(points_inside(a[:1], b)[0] or points_inside(b[:1], a)[0])


def _point_segment_distance(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Distance of every point to every segment, shape (points, segments)."""
    d = end - start
    length2 = np.sum(d * d, axis=1)
    rel = points[:, None, :] - start[None, :, :]
    with np.errstate(divide='ignore', invalid='ignore'):
        t = np.where(length2 > 0.0, np.sum(rel * d[None], axis=2) / length2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = start[None] + t[..., None] * d[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2)


def outline_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Smallest distance between the outlines of two polygons (0 when they cross).

    The paper's collision test: point-to-point, point-to-line and line-to-point minima; the
    point-to-segment distances cover all three.
    """
    if edges_intersect(a, b):
        return 0.0
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a0, a1 = _edges(a)
    b0, b1 = _edges(b)
    return float(min(_point_segment_distance(a, b0, b1).min(),
                     _point_segment_distance(b, a0, a1).min()))


def closest_points(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A pair of nearest points, one on the outline of ``a`` and one on that of ``b``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for points, poly, flip in ((a, b, False), (b, a, True)):
        start, end = _edges(poly)
        d = end - start
        length2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
        rel = points[:, None, :] - start[None, :, :]
        t = np.clip(np.sum(rel * d[None], axis=2) / length2, 0.0, 1.0)
        closest = start[None] + t[..., None] * d[None]
        dist = np.linalg.norm(points[:, None, :] - closest, axis=2)
        i, j = np.unravel_index(int(np.argmin(dist)), dist.shape)
        if best is None or dist[i, j] < best[0]:
            pair = (closest[i, j], points[i]) if flip else (points[i], closest[i, j])
            best = (float(dist[i, j]), pair[0], pair[1])
    assert best is not None
    return best[1], best[2]


def rectangle(center: tuple[float, float], size: tuple[float, float],
              chamfer: float = 0.0) -> np.ndarray:
    """An axis-aligned rectangle in pixels, top corners optionally chamfered, our winding."""
    cx, cy = center
    hw, hh = 0.5 * size[0], 0.5 * size[1]
    c = min(max(chamfer, 0.0), hw, hh)
    top, bottom, left, right = cy - hh, cy + hh, cx - hw, cx + hw
    if c > 0.0:
        # Screen counter-clockwise: down the left side, along the bottom, up the right side.
        points = [(left, top + c), (left, bottom), (right, bottom), (right, top + c),
                  (right - c, top), (left + c, top)]
    else:
        points = [(left, top), (left, bottom), (right, bottom), (right, top)]
    return np.array(points, dtype=float)
