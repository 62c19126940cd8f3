"""Collision distance between two snakes (paper, section IV-B), vectorised.

The paper's brute-force algorithm takes the minimum of three sets of distances: every point
of S1 to every point of S2, every point of S1 to every segment of S2, and every segment of S1
to every point of S2. Point-to-point distances are endpoints of the point-to-segment ones, so
the two point-to-segment sets already contain them; they are kept explicit here to follow the
paper. Going beyond it, overlapping snakes (one crossing or containing the other) have
distance 0, which the point/segment distances alone would not give.
"""

from __future__ import annotations

import numpy as np

from grasp_vision_snakes.geometry import Points, points_in_polygon, segments_intersect


def point_to_segment_distances(points: np.ndarray, polygon: Points) -> np.ndarray:
    """(M, N) distances from each of ``points`` to each segment of the closed ``polygon``."""
    start = polygon[None, :, :]
    direction = np.roll(polygon, -1, axis=0)[None] - start
    offset = points[:, None, :] - start
    length2 = np.einsum('mnk,mnk->mn', direction, direction)
    with np.errstate(divide='ignore', invalid='ignore'):
        t = np.where(length2 > 0, np.einsum('mnk,mnk->mn', offset, direction) / length2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = start + t[..., None] * direction
    return np.linalg.norm(points[:, None, :] - closest, axis=2)


def polygons_overlap(a: Points, b: Points) -> bool:
    """True when the outlines cross or touch, or one polygon lies inside the other."""
    a_next, b_next = np.roll(a, -1, axis=0), np.roll(b, -1, axis=0)
    if segments_intersect(a[:, None], a_next[:, None], b[None], b_next[None]).any():
        return True
    return bool(points_in_polygon(a[:1], b)[0] or points_in_polygon(b[:1], a)[0])


def snake_distance(a: Points, b: Points) -> float:
    """Minimum distance in pixels between snakes ``a`` and ``b``; 0 when they overlap."""
    if polygons_overlap(a, b):
        return 0.0
    point_to_point = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2).min()
    point_to_segment = point_to_segment_distances(a, b).min()
    segment_to_point = point_to_segment_distances(b, a).min()
    return float(min(point_to_point, point_to_segment, segment_to_point))
