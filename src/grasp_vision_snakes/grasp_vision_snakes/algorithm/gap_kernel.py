"""The near-contact refit's two hot loops compiled: numba versions of numpy references.

:mod:`near_contact` spends its time in numpy's cost per call, on arrays of a few dozen
points: 4-8 ms a frame while parts are near. These are its two loops as plain loops that
numba compiles, each tested against the reference it replaces (``test_gap_kernel.py``):

- :func:`outline_distances`: each point's distance to a closed outline (point to segment,
  the clamped projection), as :func:`grasp_common.collision.point_to_segment_distances`
  gives it (:func:`near_contact._distances`);
- :func:`grid_best`: for each profile, the (a, b) of the candidate grid with the least
  squared error, :func:`gap_fit.grid_best` (the coverage of each pixel by linear
  interpolation in the same table, as ``np.interp`` does).

Compiled on first use and cached on disk like :mod:`greedy_kernel`; ``make build`` and the
node's start-up warm it (:func:`greedy_backend.warm_up`), and :mod:`greedy_backend` chooses.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def outline_distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(M,) distance of each point to the closed ``polygon``'s outline."""
    count = polygon.shape[0]
    result = np.empty(points.shape[0])
    for m in range(points.shape[0]):
        px, py = points[m, 0], points[m, 1]
        best = math.inf
        for n in range(count):
            x0, y0 = polygon[n, 0], polygon[n, 1]
            following = n + 1 if n + 1 < count else 0
            dx, dy = polygon[following, 0] - x0, polygon[following, 1] - y0
            length2 = dx * dx + dy * dy
            t = ((px - x0) * dx + (py - y0) * dy) / length2 if length2 > 0 else 0.0
            t = min(max(t, 0.0), 1.0)
            gx, gy = px - x0 - t * dx, py - y0 - t * dy
            distance = math.sqrt(gx * gx + gy * gy)
            if distance < best:
                best = distance
        result[m] = best
    return result


@numba.njit(cache=True)
def _interp(x: float, start: float, step: float, values: np.ndarray) -> float:
    """np.interp on a uniform grid: the end values beyond it."""
    position = (x - start) / step
    if position <= 0.0:
        return values[0]
    last = values.shape[0] - 1
    if position >= last:
        return values[last]
    k = int(position)
    fraction = position - k
    return values[k] + fraction * (values[k + 1] - values[k])


@numba.njit(cache=True)
def _weighted(out: np.ndarray, r: np.ndarray, line: np.ndarray, gap: np.ndarray, edge: float,
              above: bool, start: float, step: float, table: np.ndarray) -> float:
    """Fills ``out`` with one object's term, w_k (line_k − g) for every pixel and channel
    (w the pixel's share below ``edge``, or above it), and returns |out|² − 2 r·out."""
    length, channels = line.shape
    sum_r, sum_square = 0.0, 0.0
    for k in range(length):
        w = _interp(edge - k, start, step, table)
        if above:
            w = 1.0 - w
        for c in range(channels):
            value = w * (line[k, c] - gap[c])
            out[k * channels + c] = value
            sum_r += r[k * channels + c] * value
            sum_square += value * value
    return sum_square - 2.0 * sum_r


@numba.njit(cache=True)
def grid_best(profiles: np.ndarray, line_a: np.ndarray, line_b: np.ndarray, gap: np.ndarray,
              a: np.ndarray, b: np.ndarray, start: float, step: float, table: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per profile (P, K, C), the candidates a (P, NA) and b (P, NB), b ≥ a, with the least
    squared error of I_k = w_a,k A_k + (1 − w_a,k − w_b,k) g + w_b,k B_k (gap_fit); the
    coverage table is (start, step, values). As the reference, by its expansion:
    E = |r|² − 2 r·u(a) + |u(a)|² − 2 r·v(b) + |v(b)|² + 2 u(a)·v(b)."""
    count, length, channels = profiles.shape
    size = length * channels
    best_a, best_b = np.empty(count), np.empty(count)
    best_error = np.empty(count)
    u = np.empty((a.shape[1], size))
    v = np.empty((b.shape[1], size))
    r = np.empty(size)
    own = np.empty(a.shape[1])  # |u|² − 2 r·u
    other = np.empty(b.shape[1])  # |v|² − 2 r·v
    for p in range(count):
        total = 0.0
        for k in range(length):
            for c in range(channels):
                value = profiles[p, k, c] - gap[p, c]
                r[k * channels + c] = value
                total += value * value
        for i in range(a.shape[1]):
            own[i] = _weighted(u[i], r, line_a[p], gap[p], a[p, i], False, start, step, table)
        for j in range(b.shape[1]):
            other[j] = _weighted(v[j], r, line_b[p], gap[p], b[p, j], True, start, step,
                                 table)
        lowest, at_a, at_b = math.inf, 0, 0
        for i in range(a.shape[1]):
            for j in range(b.shape[1]):
                if b[p, j] < a[p, i]:
                    continue
                cross = 0.0
                for n in range(size):
                    cross += u[i, n] * v[j, n]
                error = total + own[i] + other[j] + 2.0 * cross
                if error < lowest:
                    lowest, at_a, at_b = error, i, j
        best_a[p], best_b[p], best_error[p] = a[p, at_a], b[p, at_b], lowest
    return best_a, best_b, best_error
