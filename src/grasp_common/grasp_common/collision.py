"""Collision distance between two outlines (paper, section IV-B), and the closest points.

The paper's brute-force algorithm takes the minimum of three sets of distances: every point
of S1 to every point of S2, every point of S1 to every segment of S2, and every segment of S1
to every point of S2. Point-to-point distances are endpoints of the point-to-segment ones, so
the two point-to-segment sets already contain them; they are kept explicit here to follow the
paper. Going beyond it, overlapping snakes (one crossing or containing the other) have
distance 0, which the point/segment distances alone would not give.

The point-to-point distances also prune the rest: the nearest pair of points bounds the answer,
so only segments with an endpoint within that bound (plus the segment's length) of a point
can come nearer, and only segments whose start points are within their two lengths of each
other can cross. Near a contact that leaves a few pairs of the M·N: outlines of a hundred
points and more (the tracker's refined outlines) cost little more than a point-to-point test.
"""

from __future__ import annotations

import numpy as np

from grasp_common.polygons import (
    Points,
    bounding_box,
    boxes_apart,
    following,
    points_in_polygon,
    segments_intersect,
    vector_length,
)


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
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if boxes_apart(bounding_box(a), bounding_box(b)):
        return False
    a_next, b_next = np.roll(a, -1, axis=0), np.roll(b, -1, axis=0)
    if segments_intersect(a[:, None], a_next[:, None], b[None], b_next[None]).any():
        return True
    return bool(points_in_polygon(a[:1], b)[0] or points_in_polygon(b[:1], a)[0])


def _paired_point_to_segment(points: np.ndarray, start: np.ndarray,
                              end: np.ndarray) -> np.ndarray:
    """(K,) distance from points[k] to the segment start[k] → end[k]."""
    direction = end - start
    offset = points - start
    length2 = np.einsum('kc,kc->k', direction, direction)
    along = np.einsum('kc,kc->k', offset, direction)
    t = np.clip(along / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return vector_length(offset - t[:, None] * direction)


def _distance_to_box(points: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    """(M,) distance from each of ``points`` to the (filled) box (x_min, y_min, x_max, y_max)."""
    x_min, y_min, x_max, y_max = box
    dx = np.maximum(np.maximum(x_min - points[:, 0], points[:, 0] - x_max), 0.0)
    dy = np.maximum(np.maximum(y_min - points[:, 1], points[:, 1] - y_max), 0.0)
    return np.hypot(dx, dy)


def _segments_near_box(points: np.ndarray, box: tuple[float, float, float, float],
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each segment's start, end and length, and a lower bound of its distance to ``box``.

    A point of a segment is within half its length of one end, and a distance to a convex
    set changes by no more than the point moves: min(end distances) − length/2 bounds it.
    """
    end = following(points)
    length = vector_length(end - points)
    to_box = _distance_to_box(points, box)
    return end, length, np.minimum(to_box, following(to_box)) - 0.5 * length


def outline_distance(a: Points, b: Points) -> float:
    """Minimum distance in pixels between outlines ``a`` and ``b``; 0 when they overlap.

    Exact, and pruned twice. (1) A segment of ``a`` farther from ``b``'s bounding box than
    an upper bound of the answer (one point of ``a`` to every point of ``b``, and back)
    cannot hold the nearest point; nor the other way round. (2) Of the segment pairs left,
    only those whose start points are within ``best`` + both lengths of each other can come
    nearer than the nearest pair of start points, ``best``: for those the exact
    segment-to-segment distance is taken, 0 when they cross (the paper's point-to-segment
    sets, with its point-to-point set as their ends). With a finger a few pixels from the
    object that leaves a few dozen of the M·N pairs. One outline inside the other has
    distance 0 too.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    # A point of one inside the other: nested, or crossing; 0 either way.
    if points_in_polygon(a[:1], b)[0] or points_in_polygon(b[:1], a)[0]:
        return 0.0
    a_end, a_length, a_low = _segments_near_box(a, bounding_box(b))
    b_end, b_length, b_low = _segments_near_box(b, bounding_box(a))
    upper = min(float(vector_length(b - a[int(np.argmin(a_low))]).min()),
                float(vector_length(a - b[int(np.argmin(b_low))]).min()))
    keep_a, keep_b = np.flatnonzero(a_low <= upper), np.flatnonzero(b_low <= upper)
    a, a_end, a_length = a[keep_a], a_end[keep_a], a_length[keep_a]
    b, b_end, b_length = b[keep_b], b_end[keep_b], b_length[keep_b]
    # start to start: d[i, j] = |a_i − b_j|, a distance the answer is at most
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    best = min(upper, float(d.min()))
    # segment i of a and segment j of b: every point within its length of its start
    i, j = np.nonzero(d <= best + a_length[:, None] + b_length[None, :])
    a, a_end, b, b_end = a[i], a_end[i], b[j], b_end[j]
    if segments_intersect(a, a_end, b, b_end).any():
        return 0.0
    # Of a pair's four end-to-segment distances, the starts' two: each end is the start of
    # the next segment, whose pair is pruned only where it is farther than the answer.
    return min(best, float(_paired_point_to_segment(a, b, b_end).min()),
               float(_paired_point_to_segment(b, a, a_end).min()))


def closest_points(a: Points, b: Points) -> tuple[float, np.ndarray, np.ndarray]:
    """(distance, point on a, point on b) of the nearest pair of outline points.

    The distance is that of the outlines alone: it is not 0 for nested polygons, whose
    outlines do not meet (:func:`outline_distance` is); callers that need the direction in
    which a gap closes (the supervisor, the simulator's contact search) want the points.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for points, polygon, flip in ((a, b, False), (b, a, True)):
        start = polygon
        direction = following(polygon) - start
        length2 = np.maximum(np.einsum('nk,nk->n', direction, direction), 1e-300)
        offset = points[:, None, :] - start[None, :, :]
        t = np.clip(np.einsum('mnk,nk->mn', offset, direction) / length2, 0.0, 1.0)
        foot = start[None] + t[..., None] * direction[None]
        distance = vector_length(points[:, None, :] - foot)
        i, j = np.unravel_index(int(np.argmin(distance)), distance.shape)
        if best is None or distance[i, j] < best[0]:
            pair = (foot[i, j], points[i]) if flip else (points[i], foot[i, j])
            best = (float(distance[i, j]), pair[0].copy(), pair[1].copy())
    assert best is not None
    return best
