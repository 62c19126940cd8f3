"""The collision distance compiled: :func:`grasp_common.collision.outline_distance` as numba loops.

The same distance as the numpy reference (the paper's section IV-B: point to point, point to
segment and segment to point, 0 for outlines that cross or nest), one segment pair at a
time. The reference's pruning is shaped by numpy's cost per call (about forty calls a pair of
outlines, 0.3-0.7 ms for the tracker's 90-point outlines, three pairs a frame); here one pass
over the M·N segment pairs skips a pair whose start points are farther apart than the best
distance so far plus both segments' lengths (no point of either can come nearer), and
measures the others exactly: the distances of each start to the other segment (each end is
the start of the next segment, whose pair is skipped only where it is farther), or 0 when
they cross. A pair
that crosses is never skipped (its bound is ≤ 0), so crossings are found; a nested outline
is found first, by the even-odd test of one point.

Every distance is the reference's operation (``math.hypot``, as ``np.hypot`` is the C
library's; the same clamp of the projection): the values agree to the last bits, and the
tests compare the two on random outlines. Compiled on first use, cached on disk like
:mod:`greedy_kernel` (``make build`` warms both); :mod:`greedy_backend` chooses.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def _inside(x: float, y: float, polygon: np.ndarray) -> bool:
    """Even-odd rule, as :func:`grasp_common.polygons.points_in_polygon`."""
    count = polygon.shape[0]
    inside = False
    for k in range(count):
        x0, y0 = polygon[k, 0], polygon[k, 1]
        following = k + 1 if k + 1 < count else 0
        x1, y1 = polygon[following, 0], polygon[following, 1]
        # A straddling edge has y1 ≠ y0: the division is safe (``and`` short-circuits).
        if (y0 > y) != (y1 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
            inside = not inside
    return inside


@numba.njit(cache=True)
def _point_to_segment(px: float, py: float, sx: float, sy: float, ex: float,
                      ey: float) -> float:
    """|p − the nearest point of s→e|, as ``collision._paired_point_to_segment``."""
    dx, dy = ex - sx, ey - sy
    ox, oy = px - sx, py - sy
    length2 = dx * dx + dy * dy
    along = ox * dx + oy * dy
    t = along / (length2 if length2 > 0 else 1.0)
    t = min(max(t, 0.0), 1.0)
    return math.hypot(ox - t * dx, oy - t * dy)


@numba.njit(cache=True)
def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@numba.njit(cache=True)
def _segments_intersect(ax0: float, ay0: float, ax1: float, ay1: float, bx0: float,
                        by0: float, bx1: float, by1: float) -> bool:
    """:func:`grasp_common.polygons.segments_intersect` for one pair."""
    dax, day, dbx, dby = ax1 - ax0, ay1 - ay0, bx1 - bx0, by1 - by0
    d1 = _cross(dbx, dby, ax0 - bx0, ay0 - by0)
    d2 = _cross(dbx, dby, ax1 - bx0, ay1 - by0)
    d3 = _cross(dax, day, bx0 - ax0, by0 - ay0)
    d4 = _cross(dax, day, bx1 - ax0, by1 - ay0)
    if not (d1 * d2 <= 0 and d3 * d4 <= 0):
        return False
    return (min(ax0, ax1) <= max(bx0, bx1) and min(bx0, bx1) <= max(ax0, ax1)
            and min(ay0, ay1) <= max(by0, by1) and min(by0, by1) <= max(ay0, ay1))


@numba.njit(cache=True)
def _outline_distance(a: np.ndarray, b: np.ndarray) -> float:
    m, n = a.shape[0], b.shape[0]
    if _inside(a[0, 0], a[0, 1], b) or _inside(b[0, 0], b[0, 1], a):
        return 0.0
    b_length = np.empty(n)
    for j in range(n):
        following = j + 1 if j + 1 < n else 0
        b_length[j] = math.hypot(b[following, 0] - b[j, 0], b[following, 1] - b[j, 1])
    best = math.inf
    for i in range(m):
        i_next = i + 1 if i + 1 < m else 0
        ax0, ay0, ax1, ay1 = a[i, 0], a[i, 1], a[i_next, 0], a[i_next, 1]
        a_length = math.hypot(ax1 - ax0, ay1 - ay0)
        for j in range(n):
            bx0, by0 = b[j, 0], b[j, 1]
            reach = best + a_length + b_length[j]
            dx, dy = ax0 - bx0, ay0 - by0
            if dx * dx + dy * dy > reach * reach:
                continue  # every point of both is within its length of its start
            j_next = j + 1 if j + 1 < n else 0
            bx1, by1 = b[j_next, 0], b[j_next, 1]
            if _segments_intersect(ax0, ay0, ax1, ay1, bx0, by0, bx1, by1):
                return 0.0
            # Of a segment pair's four end-to-segment distances, the start's two: each end
            # is the start of the next segment, whose pair is skipped only when farther.
            best = min(best, _point_to_segment(ax0, ay0, bx0, by0, bx1, by1),
                       _point_to_segment(bx0, by0, ax0, ay0, ax1, ay1))
    return best


def compiled_outline_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Minimum distance in pixels between outlines ``a`` and ``b``; 0 when they overlap
    (:func:`grasp_common.collision.outline_distance`, compiled: its own name, for the
    definition stays grasp_common's)."""
    return float(_outline_distance(np.ascontiguousarray(a, dtype=np.float64),
                                   np.ascontiguousarray(b, dtype=np.float64)))
