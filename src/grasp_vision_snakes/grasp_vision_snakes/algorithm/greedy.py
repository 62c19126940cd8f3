"""The greedy snake iteration of the paper, vectorised over every point of every snake.

Each iteration evaluates, for all control points at once and against the *current* snake,
every position of their window with

    E = α·E_cont + β·E_curv + γ·E_image + δ·E_balloon          (paper, equation 2)

and proposes the position of least energy for each point (the paper's simultaneous update,
not Williams & Shah's sequential one). A validation pass then keeps only the moves that leave
every snake a valid polygon: no coincident neighbours, no self-intersection, the winding kept.
The paper makes this "one trip around the snake"; here it is done for all moves at once, by
reverting the moves that touch an offending segment until none is left (usually one round).

Several snakes are concatenated into one :class:`SnakeBatch` so that three snakes cost about
what one does: numpy's per-call overhead, not arithmetic, dominates at these sizes. For the
same reason an iteration makes as few numpy calls as it can: what stays fixed during a fit is
computed once (:class:`_FitConstants`), the three normalised terms are one stack, and the
validation tests exactly only the few segment pairs whose bounding boxes overlap. Each value
is computed by the same floating-point operations as the term-by-term definitions in
:mod:`~grasp_vision_snakes.algorithm.energies` and
:mod:`~grasp_vision_snakes.algorithm.geometry`: the fit is the same to the bit.

This is the reference implementation. :mod:`~grasp_vision_snakes.algorithm.greedy_kernel` is
the same fit compiled with numba (the same values, tested against this one), and
:mod:`~grasp_vision_snakes.algorithm.greedy_backend` chooses between them
(:attr:`GreedyParameters.kernel`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from grasp_common.polygons import segments_intersect, vector_length
from grasp_vision_snakes.algorithm.energies import (
    WindowVectors,
    balloon_energy,
    classify_regions,
    continuity_energy,
    curvature_energy,
    inward_directions_of,
    normalise_windows,
    window_offsets,
)
from grasp_vision_snakes.algorithm.features import FeatureMaps
from grasp_vision_snakes.algorithm.geometry import turn_cosine

#: What runs the fit (GreedyParameters.kernel): the numba kernel when it imports and
#: compiles, else numpy ('auto'); the kernel, or numpy if it cannot ('numba'); numpy.
KERNELS = ('auto', 'numba', 'numpy')


@dataclass(frozen=True)
class GreedyParameters:
    """Weights and limits of the greedy iteration (defaults: the paper's section IV-C).

    ``kernel`` chooses the implementation (:mod:`greedy_backend`), not the result: the
    compiled kernel and the numpy reference fit the same snakes.
    """

    alpha: float = 1.0  # continuity
    beta: float = 1.0  # curvature
    gamma: float = 1.1  # image (edge strength)
    delta: float = 1.0  # balloon
    window: int = 5  # search window, window × window pixels
    balloon_threshold: float = 0.9  # ε: share of object pixels that makes a window INSIDE
    max_iterations: int = 20
    continuity_floor: float = 1.0  # px: floor on (max − min) of E_cont over a window
    curvature_floor: float = 0.5  # floor on (max − min) of E_curv (which lies in [0, 4])
    image_floor: float = 20.0  # floor on (max − min) of the edge strength, in its units
    corner_relaxation: bool = True  # β → 0 at sharp corners on strong edges
    corner_curvature: float = 1.0  # E_curv above which a local maximum is a corner (60°)
    corner_edge: float = 60.0  # edge strength a corner must sit on
    min_spacing: float = 0.5  # px: neighbours closer than this coincide
    max_turn_degrees: float = 120.0  # a move that folds the contour back more is refused
    min_energy_gain: float = 0.05  # a move must lower the point's energy by more than this
    kernel: str = 'auto'  # one of KERNELS

    def __post_init__(self) -> None:
        if self.kernel not in KERNELS:
            raise ValueError(f'kernel must be one of {", ".join(KERNELS)}, got {self.kernel!r}')


@dataclass
class SnakeBatch:
    """Closed snakes concatenated: point i of the batch belongs to snake ``snake[i]``."""

    snake: np.ndarray  # (P,) snake index of each point
    prev: np.ndarray  # (P,) batch index of the previous point of the same snake
    next: np.ndarray  # (P,) batch index of the next point of the same snake
    counts: np.ndarray  # (S,) points per snake

    @classmethod
    def of(cls, snakes: list[np.ndarray]) -> SnakeBatch:
        counts = np.array([len(s) for s in snakes], dtype=np.intp)
        ends = np.cumsum(counts)
        starts = ends - counts
        index = np.arange(counts.sum())
        prev, nxt = index - 1, index + 1
        prev[starts] = ends - 1  # each snake closes on itself
        nxt[ends - 1] = starts
        return cls(snake=np.repeat(np.arange(len(snakes)), counts), prev=prev, next=nxt,
                   counts=counts)

    @cached_property
    def around(self) -> np.ndarray:
        """(2, P) ``prev`` and ``next``: both neighbours of every point in one index."""
        return np.stack((self.prev, self.next))

    @cached_property
    def starts(self) -> np.ndarray:
        """(S,) batch index of each snake's first point (a snake's points are contiguous)."""
        return np.concatenate([[0], np.cumsum(self.counts)[:-1]]).astype(np.intp)

    def split(self, points: np.ndarray) -> list[np.ndarray]:
        return np.split(points, np.cumsum(self.counts)[:-1])

    def per_snake_sum(self, values: np.ndarray) -> np.ndarray:
        return np.bincount(self.snake, weights=values, minlength=len(self.counts))

    def signed_areas(self, points: np.ndarray) -> np.ndarray:
        x, y = points[:, 0], points[:, 1]
        return 0.5 * self.per_snake_sum(x * y[self.next] - x[self.next] * y)


@dataclass
class StepResult:
    candidates: np.ndarray  # (P, K, 2) every window position of every point
    energies: np.ndarray  # (P, K) their total energy (offset (0, 0), staying, first)
    proposed: np.ndarray  # (P, 2) the position of least energy of each point


class _FitConstants:
    """What stays fixed during one fit, computed once instead of every iteration.

    The window's offsets, the image bounds, the floors and weights of the normalised terms,
    buffers for them, and for each point where its snake's maps lie in the flat feature
    buffers (the per-snake constants of :meth:`FeatureMaps.flat_index`, gathered per point).

    Memory layout: window position k of point p is element [k, p] of (K, P) arrays, x and y
    in separate planes (2, K, P). numpy runs its inner loops over the last axis; it is then
    P long (not 2, nor K), and the reductions over each point's window (min, max) go over
    the first axis, element-wise over whole rows. The functions of :mod:`energies` see the
    same arrays as their (P, K) transposes, so they read as the paper's terms.
    """

    def __init__(
        self, batch: SnakeBatch, maps: FeatureMaps, params: GreedyParameters,
        offsets: np.ndarray, image_size: tuple[int, int],
    ):
        width, height = image_size
        self.maps, self.params, self.offsets = maps, params, offsets
        self.offset_planes = np.ascontiguousarray(offsets.T)[:, :, None]  # (2, K, 1)
        self.image_last = np.array([width - 1, height - 1], dtype=np.float64).reshape(2, 1, 1)
        snake = batch.snake
        size = np.array((maps.widths, maps.heights), dtype=np.float64)[:, snake]  # (2, P)
        origin = np.array((maps.x0, maps.y0), dtype=np.float64)[:, snake]  # (2, P)
        self.low = origin[:, None, :]  # (2, 1, P): the region's first and last pixel
        self.high = (origin + size - 1.0)[:, None, :]
        self.row = size[0]  # (P,) a row's length
        # Buffer index of pixel (x, y): start + (y − y0)·width + (x − x0).
        self.start = maps.offsets[snake] - origin[1] * size[0] - origin[0]  # (P,)
        count = len(snake)
        self.rows = np.arange(count)
        self.floors = np.array(
            [params.continuity_floor, params.curvature_floor, params.image_floor]
        ).reshape(3, 1, 1)
        # Buffer index of window position k of a point at (x, y), less y·width + x: (K, P).
        self.window_index = self.start + offsets[:, 1:] * self.row + offsets[:, :1]
        self.reach = float(np.abs(offsets).max())  # px a point moves at most per iteration
        # α, β (per point: corners relax it), and −γ: the stack holds g, not E_image = −g.
        self.weights = np.empty((3, count, 1))
        self.weights[0], self.weights[2] = params.alpha, -params.gamma
        # E_cont, E_curv and g, then the same normalised and weighted: (3, P, K) views.
        self.raw = np.empty((3, len(offsets), count)).transpose(0, 2, 1)
        self.terms = np.empty((3, len(offsets), count)).transpose(0, 2, 1)

    def iterations_inside(self, points: np.ndarray) -> int:
        """How many iterations starting from ``points`` keep every candidate inside its
        snake's region (so inside the image too), given whole-pixel ``points``; 0 if not.

        A point moves by at most ``reach`` px an iteration, so iteration t's candidates
        lie within t·reach of where the fit started. Those iterations need no clamping
        and find their pixels by one addition (:func:`_greedy_step`'s fast path). The
        region has the tracker's search margin all round, so that is most of a fit.
        """
        if not (points == np.rint(points)).all():
            return 0
        xy = points.T[:, None, :]  # (2, 1, P), like low and high
        room = min(float((xy - self.low).min()), float((self.high - xy).min()))
        return max(int(room // self.reach), 0)

    def flat_index(self, planes: np.ndarray) -> np.ndarray:
        """Buffer index of pixels (2, K, P) in point p's snake's maps, clamped: (K, P).

        :meth:`FeatureMaps.flat_index` in floating point (exact: the values are integers far
        below 2**53), without its per-call gathering of each snake's constants.
        """
        cell = np.rint(planes)
        np.maximum(cell, self.low, out=cell)
        np.minimum(cell, self.high, out=cell)
        index = cell[1] * self.row
        index += cell[0]
        index += self.start
        return index.astype(np.intp)


def greedy_step(
    points: np.ndarray,
    batch: SnakeBatch,
    maps: FeatureMaps,
    params: GreedyParameters,
    offsets: np.ndarray,
    image_size: tuple[int, int],
) -> StepResult:
    """Evaluate every window position of every point against the current snakes."""
    return _greedy_step(points, batch, _FitConstants(batch, maps, params, offsets, image_size))


def _greedy_step(points: np.ndarray, batch: SnakeBatch, fixed: _FitConstants,
                 inside: bool = False) -> StepResult:
    """:func:`greedy_step` with the fit's constants (equation 2 for every candidate).

    ``inside``: every candidate is a whole pixel inside its region (the fit knows when,
    :meth:`_FitConstants.iterations_inside`); then nothing needs clamping and the pixels'
    buffer indices are exact integer sums, the same values :meth:`~_FitConstants.flat_index`
    finds by rounding and clamping.
    """
    params, maps = fixed.params, fixed.maps
    around = points[batch.around]  # (2, P, 2): p_{i−1}, p_{i+1}
    prev, nxt = around
    to_around = around - points
    distance = vector_length(to_around)  # |p_{i−1} − p_i|, |p_{i+1} − p_i|
    planes = fixed.offset_planes + points.T[:, None, :]  # (2, K, P): x, y of each candidate
    if inside:
        pixel = fixed.window_index + (points[:, 1] * fixed.row + points[:, 0])
        pixel = pixel.astype(np.intp)
    else:
        np.maximum(planes, 0.0, out=planes)  # np.clip to the image, without its wrapper
        np.minimum(planes, fixed.image_last, out=planes)
        pixel = fixed.flat_index(planes)
    candidates = planes.transpose(2, 1, 0)  # (P, K, 2)

    mean_spacing = (batch.per_snake_sum(distance[1]) / batch.counts)[batch.snake]
    vectors = WindowVectors.of_planes(planes, prev, nxt)
    raw = fixed.raw
    continuity_energy(vectors, mean_spacing, out=raw[0])
    curvature_energy(vectors, out=raw[1])
    edge = maps.edge[pixel].T  # (P, K)
    raw[2] = edge
    terms = normalise_windows(raw, fixed.floors, out=fixed.terms)
    # Offset (0, 0) comes first: its pixel is the point's own (clamping to the image, then
    # to the region inside it, is clamping to the region).
    regions = classify_regions(maps.fraction[pixel[0]], params.balloon_threshold)
    normals = inward_directions_of(to_around, distance, nxt - prev)  # the sign is enough
    balloon = balloon_energy(fixed.offsets, normals, regions)

    weights = fixed.weights
    if params.corner_relaxation:
        # Williams & Shah: no curvature penalty where the contour really has a corner, i.e.
        # the curvature of the current position (offset 0 comes first) is a local maximum,
        # above a threshold, on a strong edge.
        here = raw[1, :, 0]
        corner = here > params.corner_curvature
        if corner.any():  # a smooth contour (a disc) has none: skip the rest
            corner &= (here >= here[batch.around]).all(axis=0)
            corner &= edge[:, 0] > params.corner_edge
        np.multiply(~corner, params.beta, out=weights[1, :, 0])  # β, or 0 at a corner
    else:
        weights[1] = params.beta

    terms *= weights  # α·E_cont, β·E_curv, −γ·(normalised g) = γ·E_image
    total = np.add(terms[0], terms[1])
    total += terms[2]
    if params.delta != 1.0:
        balloon *= params.delta
    total += balloon
    best = total.argmin(axis=1)
    rows = fixed.rows
    best[total[rows, best] > total[:, 0] - params.min_energy_gain] = 0
    return StepResult(candidates, total, candidates[rows, best])


def turn_cosines(points: np.ndarray, batch: SnakeBatch) -> np.ndarray:
    """cos of the turn at each point between its incoming and outgoing segment."""
    return turn_cosine(points - points[batch.prev], points[batch.next] - points)


def _rows_differ(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(P,) whether point p of ``a`` differs from point p of ``b`` ((P, 2) arrays).

    Float64 and C-contiguous: the (x, y) rows compared as complex numbers, one call
    instead of a comparison and a reduction (complex equality is equality of both parts).
    """
    if a.dtype == b.dtype == np.float64 and a.flags.c_contiguous and b.flags.c_contiguous:
        return (a.view(np.complex128) != b.view(np.complex128))[:, 0]
    return np.any(a != b, axis=1)


def _cosines(incoming: np.ndarray, outgoing: np.ndarray, norms: np.ndarray) -> np.ndarray:
    """:func:`turn_cosine` given norms = |incoming|·|outgoing| (lengths the caller has)."""
    cosine = incoming[..., 0] * outgoing[..., 0]
    cosine += incoming[..., 1] * outgoing[..., 1]
    directed = norms > 0
    if directed.all():
        cosine /= norms
        return cosine
    with np.errstate(divide='ignore', invalid='ignore'):
        cosine /= norms
    np.copyto(cosine, -1.0, where=~directed)
    return cosine


def _boxes(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding boxes of segments (N, 2) → (N, 2): their low and high corners, (2, N) each.

    As x and y planes, contiguous, so that :func:`_near_pairs` loops over segments.
    """
    return np.minimum(starts, ends).T.copy(), np.maximum(starts, ends).T.copy()


def _near_pairs(
    a_low: np.ndarray, a_high: np.ndarray, b_low: np.ndarray, b_high: np.ndarray
) -> np.ndarray:
    """(A, B) whether the boxes of :func:`_boxes` of segments a and b overlap.

    The box half of :func:`segments_intersect`, over all pairs: few pass it, and only they
    need its straddle test (which is the costly half).
    """
    near = a_low[:, :, None] <= b_high[:, None, :]
    near &= b_low[:, None, :] <= a_high[:, :, None]
    return near[0] & near[1]


def winding_of(points: np.ndarray, batch: SnakeBatch) -> np.ndarray:
    """(S,) the sign of each snake's signed area: its winding, which no move may flip."""
    return np.sign(batch.signed_areas(points))


def _offending_moves(
    old: np.ndarray, new: np.ndarray, batch: SnakeBatch, min_spacing: float, min_cosine: float,
    winding: np.ndarray,
) -> np.ndarray:
    """Moved points of ``new`` that take part in an invalid configuration (P,) bool.

    ``winding`` is :func:`winding_of` ``old`` (a fit keeps it: it refuses the moves that
    would change it).
    """
    following, preceding = batch.next, batch.prev
    moved = _rows_differ(new, old)
    if not moved.any():
        return moved
    incoming = new - new[preceding]  # segment prev → i; segment i → next is incoming[next]
    length = vector_length(incoming)
    ends = new[following]
    bad_segment = length[following] < min_spacing
    # Segments with a moved end against every segment of their snake but themselves and
    # their neighbours (which share an end with them); the exact test only where the
    # bounding boxes overlap, which is rare.
    tested = np.flatnonzero(moved | moved[following])
    low, high = _boxes(new, ends)
    near = _near_pairs(low[:, tested], high[:, tested], low, high)
    rows = np.arange(len(tested))
    near[rows, tested] = False
    near[rows, following[tested]] = False
    near[rows, preceding[tested]] = False
    pairs = np.flatnonzero(near)
    if len(pairs):
        row, other = np.divmod(pairs, len(new))
        segment = tested[row]
        if len(batch.counts) > 1:
            same = batch.snake[other] == batch.snake[segment]
            segment, other = segment[same], other[same]
        hits = segments_intersect(new[segment], ends[segment], new[other], ends[other])
        bad_segment[segment[hits]] = True
        bad_segment[other[hits]] = True
    sharp = _cosines(incoming, incoming[following], length * length[following]) < min_cosine
    if sharp.any():  # a fold is a sharp turn that was not one before
        folds = sharp & (turn_cosines(old, batch) >= min_cosine)
        bad_segment |= folds | folds[following]
    # A point is an endpoint of its own segment and of its predecessor's.
    offending = (bad_segment | bad_segment[preceding]) & moved
    # Winding: the shoelace sum of SnakeBatch.signed_areas (its sign; the ½ changes none).
    cross = new[:, 0] * ends[:, 1]
    cross -= ends[:, 0] * new[:, 1]
    flipped = np.sign(batch.per_snake_sum(cross)) != winding
    if flipped.any():
        offending |= flipped[batch.snake] & moved
    return offending


def _valid_positions(
    points: np.ndarray, index: int, candidates: np.ndarray, batch: SnakeBatch,
    min_spacing: float, min_cosine: float,
) -> np.ndarray:
    """Which ``candidates`` (K, 2) point ``index`` may move to, all else staying (K,)."""
    prev, nxt = batch.prev[index], batch.next[index]
    before, after = batch.prev[prev], batch.next[nxt]
    first = batch.starts[batch.snake[index]]
    own = slice(first, first + batch.counts[batch.snake[index]])  # its snake's segments
    at_prev, at_next = points[prev], points[nxt]
    count = len(candidates)
    # The chain before → prev → c → next → after, for every candidate c.
    chain = np.empty((4, count, 2))
    chain[0] = at_prev - points[before]
    np.subtract(candidates, at_prev, out=chain[1])
    np.subtract(at_next, candidates, out=chain[2])
    chain[3] = points[after] - at_next
    length = vector_length(chain)
    ok = (length[1] >= min_spacing) & (length[2] >= min_spacing)
    turns = _cosines(chain[:-1], chain[1:], length[:-1] * length[1:])  # at prev, c, next
    ok &= (turns >= min_cosine).all(axis=0)
    # Its two new segments, prev → c and c → next, against the snake's others.
    seg_start: np.ndarray = np.empty((2, count, 2))  # (2·K, 2) further down
    seg_end: np.ndarray = np.empty((2, count, 2))
    seg_start[0], seg_start[1] = at_prev, candidates
    seg_end[0], seg_end[1] = candidates, at_next
    seg_start, seg_end = seg_start.reshape(-1, 2), seg_end.reshape(-1, 2)
    starts, ends = points[own], points[batch.next[own]]
    near = _near_pairs(*_boxes(seg_start, seg_end), *_boxes(starts, ends))
    near = near.reshape(2, count, -1)
    near[0, :, [before - first, prev - first, index - first]] = False  # adjacent segments
    near[1, :, [prev - first, index - first, nxt - first]] = False
    row, column = np.divmod(np.flatnonzero(near), near.shape[2])
    if len(row):
        hits = segments_intersect(seg_start[row], seg_end[row], starts[column], ends[column])
        ok[row[hits] % count] = False
    return ok


def keep_valid_moves(
    old: np.ndarray,
    step: StepResult,
    batch: SnakeBatch,
    min_spacing: float,
    max_turn_degrees: float = 120.0,
    max_repairs: int = 16,
    winding: np.ndarray | None = None,
) -> np.ndarray:
    """The validation pass: the proposed moves that keep every snake valid.

    Invalid: two neighbours closer than ``min_spacing``, a segment crossing a non-adjacent
    segment of its own snake, a snake whose winding flips, or a fold: a point where the
    contour turns back by more than ``max_turn_degrees`` (a fold of simultaneous moves
    locks its points, since every way out crosses). ``old`` must be valid.

    All proposals are checked at once (only segments with a moved endpoint, against all
    segments). The offending points are set back, and then, one at a time as on the paper's
    trip around the snake, each takes its best candidate that is valid given where every
    other point now is (at worst, staying). Setting both points of a clashing pair back and
    leaving it there would lock them: they would propose the same clash forever.
    """
    min_cosine = np.cos(np.radians(max_turn_degrees))
    if winding is None:
        winding = winding_of(old, batch)
    new = step.proposed.copy()
    offending = _offending_moves(old, new, batch, min_spacing, min_cosine, winding)
    if not offending.any():
        return new
    repairs = np.flatnonzero(offending)
    new[offending] = old[offending]
    # Setting points back can still leave clashes among the moves kept: rare, set back too.
    for _ in range(len(old)):
        clash = _offending_moves(old, new, batch, min_spacing, min_cosine, winding)
        if not clash.any():
            break
        new[clash] = old[clash]
    for index in repairs[:max_repairs]:
        order = np.argsort(step.energies[index], kind='stable')
        order = order[step.energies[index][order] < step.energies[index][0]]
        if len(order) == 0:
            continue
        valid = _valid_positions(new, index, step.candidates[index][order], batch,
                                 min_spacing, min_cosine)
        if valid.any():
            new[index] = step.candidates[index][order[np.argmax(valid)]]
    return new


def _energy_at(step: StepResult, positions: np.ndarray) -> np.ndarray:
    """Total energy of each point at ``positions`` (one of its candidates)."""
    candidates = step.candidates
    chosen = candidates[..., 0] == positions[:, None, 0]
    chosen &= candidates[..., 1] == positions[:, None, 1]
    return step.energies[np.arange(len(positions)), np.argmax(chosen, axis=1)]


@dataclass
class FitResult:
    snakes: list[np.ndarray]
    iterations: np.ndarray  # (S,) iterations in which the snake still moved
    points_moved: np.ndarray  # (S,) points moved over the whole fit
    energy: np.ndarray  # (S,) mean energy per point at the end


def fit_snakes(
    snakes: list[np.ndarray],
    maps: FeatureMaps,
    params: GreedyParameters,
    image_size: tuple[int, int],
    max_iterations: list[int] | None = None,
) -> FitResult:
    """Iterate the greedy step until no point moves (or only oscillates), or max_iterations.

    ``max_iterations``: per snake, its own cap (at most ``params.max_iterations``); a snake
    past its cap keeps its points while the others go on.

    The paper saw segments "oscillate between local minima" within a pixel of each other.
    Two things keep that from running every frame to the cap: a point moves only when the
    move lowers its energy by more than ``min_energy_gain`` (noise-sized gains would set it
    swinging, and its swing its neighbours), and the fit ends once every point that moves
    is back where it was two iterations ago (only oscillating: the last state is as good).
    """
    batch = SnakeBatch.of(snakes)
    fixed = _FitConstants(batch, maps, params, window_offsets(params.window), image_size)
    points = np.concatenate(snakes).astype(np.float64)
    iterations = np.zeros(len(snakes), dtype=np.intp)
    moved_total = np.zeros(len(snakes), dtype=np.intp)
    before_last = np.full_like(points, np.nan)
    step = None
    inside_until = fixed.iterations_inside(points)
    winding = winding_of(points, batch)  # kept by every iteration: computed once
    caps = None if max_iterations is None else \
        np.minimum(np.asarray(max_iterations, dtype=np.intp), params.max_iterations)
    for iteration in range(1, params.max_iterations + 1):
        step = _greedy_step(points, batch, fixed, iteration <= inside_until)
        new = keep_valid_moves(points, step, batch, params.min_spacing, params.max_turn_degrees,
                               winding=winding)
        if caps is not None and (caps < iteration).any():
            if (caps < iteration).all():
                break
            frozen = (caps < iteration)[batch.snake]
            new[frozen] = points[frozen]
        progressing = _rows_differ(new, points)
        if progressing.any():
            progressing &= _rows_differ(new, before_last)
        if len(snakes) == 1:
            moved: np.integer | np.bool = np.count_nonzero(progressing)
            if moved:
                iterations[0] = iteration
                moved_total[0] += moved
        else:
            moved_per_snake = np.bincount(batch.snake, weights=progressing,
                                          minlength=len(snakes))
            iterations[moved_per_snake > 0] = iteration
            moved_total += moved_per_snake.astype(np.intp)
            moved = progressing.any()
        before_last, points = points, new
        if not moved:
            break
    energy = _energy_at(step, points) if step is not None else np.zeros(len(points))
    mean_energy = batch.per_snake_sum(energy) / batch.counts
    return FitResult(batch.split(points), iterations, moved_total, mean_energy)
