"""The greedy fit compiled: equation 2, the validation pass and the stop rules as numba loops.

The same fit as :func:`~grasp_vision_snakes.algorithm.greedy.fit_snakes`, the numpy reference,
written one point and one window position at a time in loops that numba compiles
(``@numba.njit(cache=True)``, no fastmath: every operation is the IEEE operation the numpy
path performs, in the same order, so the values are the same to the bit). Where the numpy
path is shaped by numpy's per-call cost (x/y planes, one stack of normalised terms, the box
test before the exact one, the ``inside`` fast path), the loops compute the definition the
numpy path is documented to equal:

- every candidate is clamped to the image and its pixel to its snake's region (the numpy
  fast path skips that when nothing needs it: the same pixels);
- a segment pair is tested exactly only where the bounding boxes overlap (the box half of
  :func:`~grasp_common.polygons.segments_intersect`, which it repeats: the same answer);
- the repair of an offending point takes its first valid candidate in the order of energy
  (numpy tests them all and takes the first valid one).

The sums are matched by construction rather than by the same call: the mean spacing, the
shoelace sums and the mean energies are sequential sums per snake, point by point, which is
what ``np.bincount`` with weights does. The colour fraction, float32, is compared with
float32 thresholds, as numpy compares a float32 array with a Python float. numba's
``math.hypot`` is the C library's, as ``np.hypot`` is.

The first call compiles (15–25 s on a 2-core machine); numba caches the machine code on
disk, next to this file, or, where that is not writable (an installed, read-only package), in
the user-wide cache directory (``$NUMBA_CACHE_DIR``, else ``~/.cache/numba``), and a later
process loads it in well under a second. :mod:`greedy_backend` chooses between this and the
numpy reference and warms it up.
"""

from __future__ import annotations

from functools import lru_cache
import math
from typing import NamedTuple

import numba
import numpy as np

from grasp_vision_snakes.algorithm.energies import EDGE, INSIDE, OUTSIDE, window_offsets
from grasp_vision_snakes.algorithm.features import FeatureMaps
from grasp_vision_snakes.algorithm.greedy import (
    FitResult,
    GreedyParameters,
    SnakeBatch,
    StepResult,
)

#: How every kernel is compiled: cached on disk; x/0 gives inf or NaN as in numpy (numba's
#: default raises ZeroDivisionError); no fastmath (no reassociation, no fused multiply-add).
_compiled = numba.njit(cache=True, error_model='numpy', nogil=True)

# Repairs of offending points per iteration (keep_valid_moves' default).
MAX_REPAIRS = 16


class KernelBatch(NamedTuple):
    """:class:`SnakeBatch` as the kernels take it (all intp arrays)."""

    prev: np.ndarray  # (P,) batch index of the previous point of the same snake
    next: np.ndarray  # (P,) of the next one
    snake: np.ndarray  # (P,) snake of each point
    counts: np.ndarray  # (S,) points per snake
    starts: np.ndarray  # (S,) batch index of each snake's first point


class KernelMaps(NamedTuple):
    """:class:`FeatureMaps` as the kernels take it: the flat buffers and each region."""

    edge: np.ndarray  # (total,) edge strength (int16)
    fraction: np.ndarray  # (total,) object fraction (float32)
    x0: np.ndarray  # (S,) each snake's region: first column,
    y0: np.ndarray  # first row,
    width: np.ndarray  # width,
    height: np.ndarray  # height,
    start: np.ndarray  # and start in the buffers


class KernelSettings(NamedTuple):
    """:class:`GreedyParameters` and the image size as the kernels take them."""

    alpha: float
    beta: float
    gamma: float
    delta: float
    continuity_floor: float
    curvature_floor: float
    image_floor: float
    inside_above: float  # float32(ε): a fraction above it is INSIDE
    outside_below: float  # float32(1 − ε): below it, OUTSIDE
    corner_relaxation: bool
    corner_curvature: float
    corner_edge: float
    min_spacing: float
    min_cosine: float  # cos(max_turn_degrees)
    min_energy_gain: float
    max_iterations: int
    last_x: float  # the image's last column and row
    last_y: float


def kernel_batch(batch: SnakeBatch) -> KernelBatch:
    return KernelBatch(batch.prev, batch.next, batch.snake, batch.counts, batch.starts)


def kernel_maps(maps: FeatureMaps) -> KernelMaps:
    """The maps' arrays, contiguous (the kernels are compiled for C-ordered arrays)."""
    c = np.ascontiguousarray
    return KernelMaps(c(maps.edge), c(maps.fraction), c(maps.x0, np.intp), c(maps.y0, np.intp),
                      c(maps.widths, np.intp), c(maps.heights, np.intp),
                      c(maps.offsets, np.intp))


@lru_cache(maxsize=32)
def kernel_settings(params: GreedyParameters, image_size: tuple[int, int]) -> KernelSettings:
    """The settings of ``params`` for an image of ``image_size`` (width, height)."""
    width, height = image_size
    threshold = params.balloon_threshold
    return KernelSettings(
        alpha=float(params.alpha), beta=float(params.beta), gamma=float(params.gamma),
        delta=float(params.delta), continuity_floor=float(params.continuity_floor),
        curvature_floor=float(params.curvature_floor), image_floor=float(params.image_floor),
        inside_above=float(np.float32(threshold)),
        outside_below=float(np.float32(1.0 - threshold)),
        corner_relaxation=bool(params.corner_relaxation),
        corner_curvature=float(params.corner_curvature), corner_edge=float(params.corner_edge),
        min_spacing=float(params.min_spacing),
        min_cosine=float(np.cos(np.radians(params.max_turn_degrees))),
        min_energy_gain=float(params.min_energy_gain),
        max_iterations=int(params.max_iterations),
        last_x=float(width - 1), last_y=float(height - 1),
    )


# --- the paper's energy, equation 2, for every window position of every point --------------

@_compiled
def _sign(value: float) -> float:
    """np.sign: −1, 0 or +1 (NaN stays NaN)."""
    if value > 0.0:
        return 1.0
    if value < 0.0:
        return -1.0
    if value == 0.0:
        return 0.0
    return value


@_compiled
def _pixel(x: float, y: float, snake: int, maps: KernelMaps) -> int:
    """Buffer index of pixel (x, y) in ``snake``'s maps, clamped to its region
    (:meth:`FeatureMaps.flat_index`: round half to even, then clamp)."""
    x0, y0 = maps.x0[snake], maps.y0[snake]
    width = maps.width[snake]
    column = min(max(int(np.rint(x)), x0), x0 + width - 1)
    row = min(max(int(np.rint(y)), y0), y0 + maps.height[snake] - 1)
    return maps.start[snake] + (row - y0) * width + (column - x0)


@_compiled
def _mean_spacings(points: np.ndarray, batch: KernelBatch) -> np.ndarray:
    """d̄ of each snake (S,): its segments' mean length, summed point by point."""
    total = np.zeros(batch.counts.shape[0])
    for i in range(points.shape[0]):
        j = batch.next[i]
        total[batch.snake[i]] += math.hypot(points[j, 0] - points[i, 0],
                                            points[j, 1] - points[i, 1])
    return total / batch.counts


@_compiled
def _inward_direction(points: np.ndarray, i: int, batch: KernelBatch) -> tuple[float, float]:
    """:func:`~energies.inward_directions_of` for point ``i``: the bisector of its two
    segments, on the object side, or the chord's left normal where it has none."""
    a, b = batch.prev[i], batch.next[i]
    px, py = points[i, 0], points[i, 1]
    to_prev_x, to_prev_y = points[a, 0] - px, points[a, 1] - py
    to_next_x, to_next_y = points[b, 0] - px, points[b, 1] - py
    to_prev = math.hypot(to_prev_x, to_prev_y)
    to_next = math.hypot(to_next_x, to_next_y)
    x = to_prev_x / to_prev + to_next_x / to_next
    y = to_prev_y / to_prev + to_next_y / to_next
    if math.isnan(x):  # a neighbour on the point: no direction
        x = 0.0
    if math.isnan(y):
        y = 0.0
    left_x = (points[b, 1] - points[a, 1]) * 1.0  # the chord p_{i+1} − p_{i−1}, turned left
    left_y = (points[b, 0] - points[a, 0]) * -1.0
    if math.hypot(x, y) < 1e-9:
        x, y = left_x, left_y
    side = x * left_x
    side += y * left_y
    if side < 0:
        x, y = -x, -y
    return x, y


@_compiled
def _raw_terms(points: np.ndarray, batch: KernelBatch, maps: KernelMaps, offsets: np.ndarray,
               settings: KernelSettings, candidates: np.ndarray, raw: np.ndarray,
               balloon: np.ndarray) -> None:
    """E_cont, E_curv and g (the edge strength) of every candidate into ``raw`` (3, P, K),
    the candidates (clamped to the image) into ``candidates`` (P, K, 2), and the balloon
    term into ``balloon`` (P, K) (equations 3–5 and the colour balloon)."""
    spacing = _mean_spacings(points, batch)
    count, window = points.shape[0], offsets.shape[0]
    for i in range(count):
        snake = batch.snake[i]
        a, b = batch.prev[i], batch.next[i]
        ax, ay, bx, by = points[a, 0], points[a, 1], points[b, 0], points[b, 1]
        d = spacing[snake]
        tolerance = 0.1 * d
        for k in range(window):
            x = offsets[k, 0] + points[i, 0]
            y = offsets[k, 1] + points[i, 1]
            x = min(max(x, 0.0), settings.last_x)  # clamped to the image
            y = min(max(y, 0.0), settings.last_y)
            candidates[i, k, 0], candidates[i, k, 1] = x, y
            back_x, back_y = x - ax, y - ay  # v_i
            forward_x, forward_y = bx - x, by - y  # v_{i+1}
            back = back_x * back_x
            back += back_y * back_y
            back = math.sqrt(back)
            forward = forward_x * forward_x
            forward += forward_y * forward_y
            forward = math.sqrt(forward)
            # Equations 3–4: the larger deviation from d̄, none within 10 % of it.
            continuity = max(abs(d - back), abs(d - forward))
            raw[0, i, k] = continuity if continuity > tolerance else 0.0
            # Equation 5: 2 − 2·cos of the turn; 4 where a vector has no direction.
            lengths = back * forward
            if lengths > 0:
                dot = back_x * forward_x
                dot += back_y * forward_y
                dot *= 2.0
                raw[1, i, k] = 2.0 - dot / lengths
            else:
                raw[1, i, k] = 4.0
            raw[2, i, k] = maps.edge[_pixel(x, y, snake, maps)]
        # The balloon: ±1 by the side of the normal a candidate lies on, 0 on an EDGE.
        fraction = maps.fraction[_pixel(candidates[i, 0, 0], candidates[i, 0, 1], snake, maps)]
        region = INSIDE if fraction > settings.inside_above else EDGE
        if fraction < settings.outside_below:
            region = OUTSIDE
        normal_x, normal_y = _inward_direction(points, i, batch)
        normal_x, normal_y = region * normal_x, region * normal_y
        for k in range(window):
            side = _sign(normal_x * offsets[k, 0] + normal_y * offsets[k, 1])
            balloon[i, k] = side * settings.delta if settings.delta != 1.0 else side


@_compiled
def _curvature_weights(raw: np.ndarray, batch: KernelBatch,
                       settings: KernelSettings) -> np.ndarray:
    """β of each point (P,): 0 at a corner (Williams & Shah), where the curvature of the
    current position is a local maximum above ``corner_curvature`` on an edge stronger than
    ``corner_edge``."""
    count = raw.shape[1]
    beta = np.full(count, settings.beta)
    if settings.corner_relaxation:
        for i in range(count):
            here = raw[1, i, 0]
            corner = (here > settings.corner_curvature and here >= raw[1, batch.prev[i], 0]
                      and here >= raw[1, batch.next[i], 0]
                      and raw[2, i, 0] > settings.corner_edge)
            beta[i] = (not corner) * settings.beta
    return beta


@_compiled
def _normalised(raw: np.ndarray, term: int, i: int, floor: float, out: np.ndarray) -> None:
    """(E − min) / max(max − min, floor) over point ``i``'s window, into ``out`` (K,)."""
    low = high = raw[term, i, 0]
    for k in range(1, raw.shape[2]):
        low = min(low, raw[term, i, k])
        high = max(high, raw[term, i, k])
    spread = max(high - low, floor)
    for k in range(raw.shape[2]):
        out[k] = (raw[term, i, k] - low) / spread


@_compiled
def greedy_step_kernel(points: np.ndarray, batch: KernelBatch, maps: KernelMaps,
                       offsets: np.ndarray, settings: KernelSettings, candidates: np.ndarray,
                       energies: np.ndarray, proposed: np.ndarray) -> None:
    """Equation 2, E = α·E_cont + β·E_curv + γ·E_image + δ·E_balloon, of every candidate
    into ``energies`` (P, K), and each point's proposed position into ``proposed`` (P, 2):
    its least-energy candidate when that gains more than ``min_energy_gain``, else staying.
    """
    count, window = points.shape[0], offsets.shape[0]
    raw, balloon = np.empty((3, count, window)), np.empty((count, window))
    _raw_terms(points, batch, maps, offsets, settings, candidates, raw, balloon)
    beta = _curvature_weights(raw, batch, settings)
    continuity, curvature, image = np.empty(window), np.empty(window), np.empty(window)
    for i in range(count):
        _normalised(raw, 0, i, settings.continuity_floor, continuity)
        _normalised(raw, 1, i, settings.curvature_floor, curvature)
        _normalised(raw, 2, i, settings.image_floor, image)  # g normalised: −E_image
        best = 0
        for k in range(window):
            total = continuity[k] * settings.alpha + curvature[k] * beta[i]
            total += image[k] * -settings.gamma
            total += balloon[i, k]
            energies[i, k] = total
            if total < energies[i, best]:  # the first least energy (np.argmin)
                best = k
        if energies[i, best] > energies[i, 0] - settings.min_energy_gain:
            best = 0
        proposed[i, 0], proposed[i, 1] = candidates[i, best, 0], candidates[i, best, 1]


# --- the validation pass ---------------------------------------------------------------------

@_compiled
def _cosine(in_x: float, in_y: float, out_x: float, out_y: float, norms: float) -> float:
    """cos of the turn between two vectors given |in|·|out|; −1 where one has no length."""
    if not norms > 0:
        return -1.0
    cosine = in_x * out_x
    cosine += in_y * out_y
    return cosine / norms


@_compiled
def _intersect(ax0: float, ay0: float, ax1: float, ay1: float,
               bx0: float, by0: float, bx1: float, by1: float) -> bool:
    """:func:`~grasp_common.polygons.segments_intersect` of a0→a1 and b0→b1: their boxes
    overlap and each one's ends lie on both sides of (or on) the other's line."""
    if not (min(ax0, ax1) <= max(bx0, bx1) and min(bx0, bx1) <= max(ax0, ax1)
            and min(ay0, ay1) <= max(by0, by1) and min(by0, by1) <= max(ay0, ay1)):
        return False
    dax, day, dbx, dby = ax1 - ax0, ay1 - ay0, bx1 - bx0, by1 - by0
    d1 = dbx * (ay0 - by0) - dby * (ax0 - bx0)
    d2 = dbx * (ay1 - by0) - dby * (ax1 - bx0)
    d3 = dax * (by0 - ay0) - day * (bx0 - ax0)
    d4 = dax * (by1 - ay0) - day * (bx1 - ax0)
    return d1 * d2 <= 0 and d3 * d4 <= 0


@_compiled
def _differ(a: np.ndarray, b: np.ndarray, i: int) -> bool:
    """Whether point ``i`` of ``a`` and of ``b`` differ (NaN differs from everything)."""
    return a[i, 0] != b[i, 0] or a[i, 1] != b[i, 1]


@_compiled
def _shoelace_signs(points: np.ndarray, batch: KernelBatch) -> np.ndarray:
    """(S,) the sign of each snake's shoelace sum: its winding (summed point by point)."""
    total = np.zeros(batch.counts.shape[0])
    for i in range(points.shape[0]):
        j = batch.next[i]
        cross = points[i, 0] * points[j, 1]
        cross -= points[j, 0] * points[i, 1]
        total[batch.snake[i]] += cross
    signs = np.empty_like(total)
    for s in range(total.shape[0]):
        signs[s] = _sign(total[s])
    return signs


@_compiled
def winding_kernel(points: np.ndarray, batch: KernelBatch) -> np.ndarray:
    """:func:`~greedy.winding_of`: the sign of each snake's signed area (S,)."""
    total = np.zeros(batch.counts.shape[0])
    for i in range(points.shape[0]):
        j = batch.next[i]
        total[batch.snake[i]] += points[i, 0] * points[j, 1] - points[j, 0] * points[i, 1]
    signs = np.empty_like(total)
    for s in range(total.shape[0]):
        signs[s] = _sign(0.5 * total[s])
    return signs


@_compiled
def _offending_moves(old: np.ndarray, new: np.ndarray, batch: KernelBatch, min_spacing: float,
                     min_cosine: float, winding: np.ndarray, offending: np.ndarray) -> bool:
    """Moved points of ``new`` in an invalid configuration into ``offending`` (P,); whether
    there is one. A segment is bad when it is shorter than ``min_spacing``, crosses a
    non-adjacent segment of its snake, or ends at a new fold (a turn sharper than
    ``min_cosine`` that ``old`` did not have); a point is offending when it moved and one of
    its two segments is bad, or its snake's winding is no longer ``winding``."""
    count = old.shape[0]
    moved = np.zeros(count, dtype=np.bool_)
    for i in range(count):
        moved[i] = _differ(new, old, i)
    offending[:] = False
    if not moved.any():
        return False
    following, preceding = batch.next, batch.prev
    incoming = np.empty((count, 2))  # segment prev → i
    length = np.empty(count)
    for i in range(count):
        incoming[i, 0] = new[i, 0] - new[preceding[i], 0]
        incoming[i, 1] = new[i, 1] - new[preceding[i], 1]
        length[i] = math.hypot(incoming[i, 0], incoming[i, 1])
    bad = np.zeros(count, dtype=np.bool_)  # segment i → next
    for i in range(count):
        bad[i] = length[following[i]] < min_spacing
    # Segments with a moved end against their snake's segments but themselves and their
    # neighbours (which share an end with them).
    for i in range(count):
        if not (moved[i] or moved[following[i]]):
            continue
        ax0, ay0 = new[i, 0], new[i, 1]
        ax1, ay1 = new[following[i], 0], new[following[i], 1]
        first = batch.starts[batch.snake[i]]
        for j in range(first, first + batch.counts[batch.snake[i]]):
            if j == i or j == following[i] or j == preceding[i]:
                continue
            k = following[j]
            if _intersect(ax0, ay0, ax1, ay1, new[j, 0], new[j, 1], new[k, 0], new[k, 1]):
                bad[i] = True
                bad[j] = True
    # Folds: a sharp turn that was not one before.
    sharp = np.empty(count, dtype=np.bool_)
    for i in range(count):
        j = following[i]
        sharp[i] = _cosine(incoming[i, 0], incoming[i, 1], incoming[j, 0], incoming[j, 1],
                           length[i] * length[j]) < min_cosine
    if sharp.any():
        folds = np.zeros(count, dtype=np.bool_)
        for i in range(count):
            if sharp[i]:
                a, b = preceding[i], following[i]
                in_x, in_y = old[i, 0] - old[a, 0], old[i, 1] - old[a, 1]
                out_x, out_y = old[b, 0] - old[i, 0], old[b, 1] - old[i, 1]
                norms = math.hypot(in_x, in_y) * math.hypot(out_x, out_y)
                dot = in_x * out_x + in_y * out_y
                folds[i] = (dot / norms if norms > 0 else -1.0) >= min_cosine
        for i in range(count):
            bad[i] |= folds[i] or folds[following[i]]
    for i in range(count):
        offending[i] = (bad[i] or bad[preceding[i]]) and moved[i]
    flipped = _shoelace_signs(new, batch) != winding
    for i in range(count):
        offending[i] |= flipped[batch.snake[i]] and moved[i]
    return bool(offending.any())


@_compiled
def _valid_position(points: np.ndarray, index: int, x: float, y: float,
                    batch: KernelBatch, min_spacing: float, min_cosine: float) -> bool:
    """Whether point ``index`` may move to (x, y), all else staying: no segment shorter than
    ``min_spacing``, no turn at it or its neighbours sharper than ``min_cosine``, and its two
    new segments crossing no other segment of its snake."""
    prev, nxt = batch.prev[index], batch.next[index]
    before, after = batch.prev[prev], batch.next[nxt]
    prev_x, prev_y = points[prev, 0], points[prev, 1]
    next_x, next_y = points[nxt, 0], points[nxt, 1]
    # The chain before → prev → (x, y) → next → after.
    c0x, c0y = prev_x - points[before, 0], prev_y - points[before, 1]
    c1x, c1y = x - prev_x, y - prev_y
    c2x, c2y = next_x - x, next_y - y
    c3x, c3y = points[after, 0] - next_x, points[after, 1] - next_y
    l0, l1 = math.hypot(c0x, c0y), math.hypot(c1x, c1y)
    l2, l3 = math.hypot(c2x, c2y), math.hypot(c3x, c3y)
    if not (l1 >= min_spacing and l2 >= min_spacing):
        return False
    if not (_cosine(c0x, c0y, c1x, c1y, l0 * l1) >= min_cosine
            and _cosine(c1x, c1y, c2x, c2y, l1 * l2) >= min_cosine
            and _cosine(c2x, c2y, c3x, c3y, l2 * l3) >= min_cosine):
        return False
    first = batch.starts[batch.snake[index]]
    for j in range(first, first + batch.counts[batch.snake[index]]):
        k = batch.next[j]
        if j != before and j != prev and j != index and _intersect(
                prev_x, prev_y, x, y, points[j, 0], points[j, 1], points[k, 0], points[k, 1]):
            return False
        if j != prev and j != index and j != nxt and _intersect(
                x, y, next_x, next_y, points[j, 0], points[j, 1], points[k, 0], points[k, 1]):
            return False
    return True


@_compiled
def keep_valid_moves_kernel(old: np.ndarray, candidates: np.ndarray, energies: np.ndarray,
                            proposed: np.ndarray, batch: KernelBatch, min_spacing: float,
                            min_cosine: float, max_repairs: int, winding: np.ndarray,
                            new: np.ndarray) -> None:
    """:func:`~greedy.keep_valid_moves` into ``new`` (P, 2): the proposed moves, the
    offending ones set back (and any that still clash), then up to ``max_repairs`` of the
    offending points, one at a time, moved to their best candidate that is valid given where
    every other point now is (at worst, staying)."""
    count = old.shape[0]
    new[:] = proposed
    offending = np.zeros(count, dtype=np.bool_)
    if not _offending_moves(old, new, batch, min_spacing, min_cosine, winding, offending):
        return
    repairs = np.flatnonzero(offending)
    for point in repairs:
        new[point] = old[point]
    clash = np.zeros(count, dtype=np.bool_)
    for _ in range(count):
        if not _offending_moves(old, new, batch, min_spacing, min_cosine, winding, clash):
            break
        for i in range(count):
            if clash[i]:
                new[i] = old[i]
    window = energies.shape[1]
    order = np.empty(window, dtype=np.intp)
    for index in repairs[:max_repairs]:
        # Candidates below staying's energy, by energy (stable: ties keep window order).
        staying = energies[index, 0]
        better = 0
        for k in range(window):
            energy = energies[index, k]
            if energy < staying:
                place = better
                while place > 0 and energies[index, order[place - 1]] > energy:
                    order[place] = order[place - 1]
                    place -= 1
                order[place] = k
                better += 1
        for m in range(better):
            x, y = candidates[index, order[m], 0], candidates[index, order[m], 1]
            if _valid_position(new, index, x, y, batch, min_spacing, min_cosine):
                new[index, 0], new[index, 1] = x, y
                break


# --- the fit ---------------------------------------------------------------------------------

@_compiled
def fit_kernel(points: np.ndarray, batch: KernelBatch, maps: KernelMaps, offsets: np.ndarray,
               settings: KernelSettings, caps: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`~greedy.fit_snakes` of the batch starting at ``points`` (P, 2).

    Iterates the greedy step and the validation pass until no point moves, or every point
    that moves is back where it was two iterations ago (only oscillating), or
    ``max_iterations``; snake s keeps its points after ``caps[s]`` iterations. Returns the
    points, and per snake the last iteration in which it moved, the points it moved in all,
    and its mean energy per point at the end.
    """
    count, window, snakes = points.shape[0], offsets.shape[0], batch.counts.shape[0]
    iterations = np.zeros(snakes, dtype=np.intp)
    moved_total = np.zeros(snakes, dtype=np.intp)
    moved = np.zeros(snakes, dtype=np.intp)
    before_last = np.full((count, 2), np.nan)
    new = np.empty((count, 2))
    candidates = np.empty((count, window, 2))
    energies = np.empty((count, window))
    proposed = np.empty((count, 2))
    winding = winding_kernel(points, batch)
    stepped = False
    for iteration in range(1, settings.max_iterations + 1):
        greedy_step_kernel(points, batch, maps, offsets, settings, candidates, energies,
                           proposed)
        stepped = True
        keep_valid_moves_kernel(points, candidates, energies, proposed, batch,
                                settings.min_spacing, settings.min_cosine, MAX_REPAIRS,
                                winding, new)
        capped = caps < iteration
        if capped.any():
            if capped.all():
                break
            for i in range(count):
                if capped[batch.snake[i]]:
                    new[i] = points[i]
        moved[:] = 0
        for i in range(count):
            if _differ(new, points, i) and _differ(new, before_last, i):
                moved[batch.snake[i]] += 1
        for s in range(snakes):
            if moved[s] > 0:
                iterations[s] = iteration
                moved_total[s] += moved[s]
        before_last, points, new = points, new, before_last
        if not moved.any():
            break
    # Each point's energy where it ended, among the last step's candidates (the first
    # equal one; the first candidate if none is).
    energy = np.zeros(snakes)
    if stepped:
        for i in range(count):
            chosen = 0
            for k in range(window):
                if candidates[i, k, 0] == points[i, 0] and candidates[i, k, 1] == points[i, 1]:
                    chosen = k
                    break
            energy[batch.snake[i]] += energies[i, chosen]
    return points, iterations, moved_total, energy / batch.counts


# --- the entry points, with the arguments of the numpy reference -----------------------------

def fit_snakes(
    snakes: list[np.ndarray],
    maps: FeatureMaps,
    params: GreedyParameters,
    image_size: tuple[int, int],
    max_iterations: list[int] | None = None,
) -> FitResult:
    """:func:`greedy.fit_snakes`, compiled: the same snakes, iterations, points moved and
    energies."""
    batch = SnakeBatch.of(snakes)
    settings = kernel_settings(params, tuple(image_size))
    caps = np.full(len(snakes), settings.max_iterations, dtype=np.intp)
    if max_iterations is not None:
        caps = np.minimum(np.asarray(max_iterations, dtype=np.intp), caps)
    points, iterations, moved, energy = fit_kernel(
        np.concatenate(snakes).astype(np.float64), kernel_batch(batch), kernel_maps(maps),
        window_offsets(params.window), settings, caps)
    return FitResult(batch.split(points), iterations, moved, energy)


def greedy_step(points: np.ndarray, batch: SnakeBatch, maps: FeatureMaps,
                params: GreedyParameters, offsets: np.ndarray,
                image_size: tuple[int, int]) -> StepResult:
    """:func:`greedy.greedy_step`, compiled (one iteration's energies, for tests)."""
    count, window = len(points), len(offsets)
    candidates, energies = np.empty((count, window, 2)), np.empty((count, window))
    proposed = np.empty((count, 2))
    greedy_step_kernel(np.ascontiguousarray(points, dtype=np.float64), kernel_batch(batch),
                       kernel_maps(maps), np.ascontiguousarray(offsets, dtype=np.float64),
                       kernel_settings(params, tuple(image_size)), candidates, energies,
                       proposed)
    return StepResult(candidates, energies, proposed)


def keep_valid_moves(old: np.ndarray, step: StepResult, batch: SnakeBatch, min_spacing: float,
                     max_turn_degrees: float = 120.0, max_repairs: int = MAX_REPAIRS,
                     winding: np.ndarray | None = None) -> np.ndarray:
    """:func:`greedy.keep_valid_moves`, compiled (one validation pass, for tests)."""
    c = np.ascontiguousarray
    old = c(old, dtype=np.float64)
    shaped = kernel_batch(batch)
    if winding is None:
        winding = winding_kernel(old, shaped)
    new = np.empty_like(old)
    keep_valid_moves_kernel(old, c(step.candidates, dtype=np.float64),
                            c(step.energies, dtype=np.float64),
                            c(step.proposed, dtype=np.float64), shaped, float(min_spacing),
                            float(np.cos(np.radians(max_turn_degrees))), int(max_repairs),
                            c(winding, dtype=np.float64), new)
    return new
