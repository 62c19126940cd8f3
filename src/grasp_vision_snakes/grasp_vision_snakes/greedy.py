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
what one does: numpy's per-call overhead, not arithmetic, dominates at these sizes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasp_vision_snakes.energies import (
    WindowVectors,
    balloon_energy,
    classify_regions,
    continuity_energy,
    curvature_energy,
    inward_normals,
    normalise_image,
    normalise_window,
    window_offsets,
)
from grasp_vision_snakes.features import FeatureMaps
from grasp_vision_snakes.geometry import segments_intersect, turn_cosine, vector_length


@dataclass(frozen=True)
class GreedyParameters:
    """Weights and limits of the greedy iteration (defaults: the paper's section IV-C)."""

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
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.intp)
        snake = np.repeat(np.arange(len(snakes)), counts)
        local = np.arange(counts.sum()) - starts[snake]
        return cls(
            snake=snake,
            prev=starts[snake] + (local - 1) % counts[snake],
            next=starts[snake] + (local + 1) % counts[snake],
            counts=counts,
        )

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


def greedy_step(
    points: np.ndarray,
    batch: SnakeBatch,
    maps: FeatureMaps,
    params: GreedyParameters,
    offsets: np.ndarray,
    image_size: tuple[int, int],
) -> StepResult:
    """Evaluate every window position of every point against the current snakes."""
    prev, nxt = points[batch.prev], points[batch.next]
    width, height = image_size
    candidates = points[:, None, :] + offsets[None]
    np.clip(candidates[..., 0], 0, width - 1, out=candidates[..., 0])
    np.clip(candidates[..., 1], 0, height - 1, out=candidates[..., 1])

    segment = vector_length(nxt - points)
    mean_spacing = (batch.per_snake_sum(segment) / batch.counts)[batch.snake]
    vectors = WindowVectors.of(candidates, prev, nxt)
    continuity = normalise_window(continuity_energy(vectors, mean_spacing), params.continuity_floor)
    raw_curvature = curvature_energy(vectors)
    curvature = normalise_window(raw_curvature, params.curvature_floor)
    edge = maps.edge[maps.flat_index(batch.snake[:, None], candidates)]
    image = normalise_image(edge, params.image_floor)
    fraction = maps.fraction[maps.flat_index(batch.snake, points)]
    regions = classify_regions(fraction, params.balloon_threshold)
    balloon = balloon_energy(offsets, inward_normals(points, prev, nxt), regions)

    beta = np.full(len(points), params.beta)
    if params.corner_relaxation:
        # Williams & Shah: no curvature penalty where the contour really has a corner, i.e.
        # the curvature of the current position (offset 0 comes first) is a local maximum,
        # above a threshold, on a strong edge.
        here = raw_curvature[:, 0]
        corner = (
            (here >= here[batch.prev]) & (here >= here[batch.next])
            & (here > params.corner_curvature) & (edge[:, 0] > params.corner_edge)
        )
        beta[corner] = 0.0

    total = (
        params.alpha * continuity + beta[:, None] * curvature
        + params.gamma * image + params.delta * balloon
    )
    best = np.argmin(total, axis=1)
    rows = np.arange(len(points))
    best[total[rows, best] > total[:, 0] - params.min_energy_gain] = 0
    return StepResult(candidates, total, candidates[rows, best])


def turn_cosines(points: np.ndarray, batch: SnakeBatch) -> np.ndarray:
    """cos of the turn at each point between its incoming and outgoing segment."""
    return turn_cosine(points - points[batch.prev], points[batch.next] - points)


def _offending_moves(
    old: np.ndarray, new: np.ndarray, batch: SnakeBatch, min_spacing: float, min_cosine: float
) -> np.ndarray:
    """Moved points of ``new`` that take part in an invalid configuration (P,) bool."""
    following = batch.next
    moved = np.any(new != old, axis=1)
    if not moved.any():
        return moved
    bad_segment = vector_length(new[following] - new) < min_spacing
    tested = np.flatnonzero(moved | moved[following])
    ends = new[following]
    hits = segments_intersect(new[tested][:, None], ends[tested][:, None], new[None], ends[None])
    other = np.arange(len(new))[None]
    hits &= batch.snake[tested][:, None] == batch.snake[other]
    hits &= (other != tested[:, None]) & (other != following[tested][:, None])
    hits &= following[other] != tested[:, None]
    bad_segment[tested] |= hits.any(axis=1)
    bad_segment |= hits.any(axis=0)
    folds = (turn_cosines(new, batch) < min_cosine) & (turn_cosines(old, batch) >= min_cosine)
    bad_segment |= folds | folds[following]
    # A point is an endpoint of its own segment and of its predecessor's.
    offending = (bad_segment | bad_segment[batch.prev]) & moved
    flipped = np.sign(batch.signed_areas(new)) != np.sign(batch.signed_areas(old))
    return offending | (flipped[batch.snake] & moved)


def _valid_positions(
    points: np.ndarray, index: int, candidates: np.ndarray, batch: SnakeBatch,
    min_spacing: float, min_cosine: float,
) -> np.ndarray:
    """Which ``candidates`` (K, 2) point ``index`` may move to, all else staying (K,)."""
    prev, nxt = batch.prev[index], batch.next[index]
    before, after = batch.prev[prev], batch.next[nxt]
    own = np.flatnonzero(batch.snake == batch.snake[index])
    starts, ends = points[own], points[batch.next[own]]
    ok = vector_length(candidates - points[prev]) >= min_spacing
    ok &= vector_length(points[nxt] - candidates) >= min_spacing
    for a, b, skip in ((points[prev], None, (before, prev, index)),
                       (None, points[nxt], (prev, index, nxt))):
        seg_start = np.broadcast_to(a, candidates.shape) if a is not None else candidates
        seg_end = np.broadcast_to(b, candidates.shape) if b is not None else candidates
        hits = segments_intersect(seg_start[:, None], seg_end[:, None], starts[None], ends[None])
        hits[:, np.isin(own, skip)] = False
        ok &= ~hits.any(axis=1)
    ok &= turn_cosine(points[prev] - points[before], candidates - points[prev]) >= min_cosine
    ok &= turn_cosine(candidates - points[prev], points[nxt] - candidates) >= min_cosine
    ok &= turn_cosine(points[nxt] - candidates, points[after] - points[nxt]) >= min_cosine
    return ok


def keep_valid_moves(
    old: np.ndarray,
    step: StepResult,
    batch: SnakeBatch,
    min_spacing: float,
    max_turn_degrees: float = 120.0,
    max_repairs: int = 16,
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
    new = step.proposed.copy()
    offending = _offending_moves(old, new, batch, min_spacing, min_cosine)
    if not offending.any():
        return new
    repairs = np.flatnonzero(offending)
    new[offending] = old[offending]
    # Setting points back can still leave clashes among the moves kept: rare, set back too.
    for _ in range(len(old)):
        clash = _offending_moves(old, new, batch, min_spacing, min_cosine)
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
    chosen = np.all(step.candidates == positions[:, None, :], axis=2)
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
) -> FitResult:
    """Iterate the greedy step until no point moves (or only oscillates), or max_iterations.

    The paper saw segments "oscillate between local minima" within a pixel of each other.
    Two things keep that from running every frame to the cap: a point moves only when the
    move lowers its energy by more than ``min_energy_gain`` (noise-sized gains would set it
    swinging, and its swing its neighbours), and the fit ends once every point that moves
    is back where it was two iterations ago (only oscillating: the last state is as good).
    """
    batch = SnakeBatch.of(snakes)
    offsets = window_offsets(params.window)
    points = np.concatenate(snakes).astype(np.float64)
    iterations = np.zeros(len(snakes), dtype=np.intp)
    moved_total = np.zeros(len(snakes), dtype=np.intp)
    before_last = np.full_like(points, np.nan)
    step = None
    for iteration in range(1, params.max_iterations + 1):
        step = greedy_step(points, batch, maps, params, offsets, image_size)
        new = keep_valid_moves(points, step, batch, params.min_spacing, params.max_turn_degrees)
        progressing = np.any(new != points, axis=1) & np.any(new != before_last, axis=1)
        moved_per_snake = np.bincount(batch.snake, weights=progressing, minlength=len(snakes))
        iterations[moved_per_snake > 0] = iteration
        moved_total += moved_per_snake.astype(np.intp)
        before_last, points = points, new
        if not progressing.any():
            break
    energy = _energy_at(step, points) if step is not None else np.zeros(len(points))
    mean_energy = batch.per_snake_sum(energy) / batch.counts
    return FitResult(batch.split(points), iterations, moved_total, mean_energy)
