"""The four energy terms of the paper's snake (section IV-A), for all candidates at once.

Shapes: P control points, each with K candidate positions (its (2w+1)×(2w+1) window).
``candidates`` is (P, K, 2); ``prev`` and ``nxt`` are the neighbours p_{i-1}, p_{i+1} (P, 2).
The paper's vectors are backward differences: v_i = p_i − p_{i−1}, v_{i+1} = p_{i+1} − p_i.

Normalisation follows Williams & Shah as OpenCV's ``cvSnakeImage`` did it: each term is
rescaled over the K candidates of its own point. Continuity and curvature become
(E − min) / (max − min), in [0, 1] (:func:`normalise_window`); the image term, computed from the
gradient magnitude g (E_image = −g), becomes (g_min − g) / (g_max − g_min), in [−1, 0]
(:func:`normalise_image`). A floor on (max − min) keeps a flat window (noise only) from being
stretched to the full range. The balloon term is already −1, 0 or +1 and is used as it is.
The paper's weights α, β, γ, δ then weigh terms of equal range, which is what they meant.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from grasp_common.polygons import vector_length

INSIDE, EDGE, OUTSIDE = 1, 0, -1


def window_offsets(window: int) -> np.ndarray:
    """(K, 2) integer offsets of a window×window search window, (0, 0) first.

    Ordered by distance from the centre, so that among equal energies the smallest move
    wins (``argmin`` takes the first): a point that has nothing to gain stays put.
    """
    return _window_offsets(window).copy()


@lru_cache(maxsize=16)
def _window_offsets(window: int) -> np.ndarray:
    """:func:`window_offsets`, computed once per window size (read-only: it is shared)."""
    if window < 3 or window % 2 == 0:
        raise ValueError(f'window must be odd and at least 3, got {window}')
    half = window // 2
    ys, xs = np.mgrid[-half:half + 1, -half:half + 1]
    offsets = np.column_stack([xs.ravel(), ys.ravel()]).astype(np.float64)
    order = np.lexsort((offsets[:, 0], offsets[:, 1], np.hypot(offsets[:, 0], offsets[:, 1])))
    offsets = offsets[order]
    offsets.flags.writeable = False
    return offsets


@dataclass(frozen=True)
class WindowVectors:
    """The paper's vectors for every candidate: v_i = c − p_{i−1}, v_{i+1} = p_{i+1} − c."""

    back: np.ndarray  # (P, K, 2) v_i
    forward: np.ndarray  # (P, K, 2) v_{i+1}
    lengths: np.ndarray  # (2, P, K) |v_i| and |v_{i+1}|

    @property
    def back_length(self) -> np.ndarray:
        return self.lengths[0]

    @property
    def forward_length(self) -> np.ndarray:
        return self.lengths[1]

    @classmethod
    def of(cls, candidates: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> WindowVectors:
        back = candidates - prev[:, None, :]
        forward = nxt[:, None, :] - candidates
        return cls(back, forward, np.stack((window_length(back[..., 0], back[..., 1]),
                                            window_length(forward[..., 0], forward[..., 1]))))

    @classmethod
    def of_planes(cls, planes: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> WindowVectors:
        """The same from candidates stored as x and y planes (2, K, P), the layout
        :mod:`greedy` computes in (the fields are (P, K, 2) and (P, K) views of it)."""
        vectors = np.empty((2, *planes.shape))  # v_i, v_{i+1}; x, y; K; P
        np.subtract(planes, prev.T[:, None, :], out=vectors[0])
        np.subtract(nxt.T[:, None, :], planes, out=vectors[1])
        return cls(vectors[0].transpose(2, 1, 0), vectors[1].transpose(2, 1, 0),
                   window_length(vectors[:, 0], vectors[:, 1]).transpose(0, 2, 1))


def window_length(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """|(x, y)| of the window vectors as √(x² + y²), not ``np.hypot``.

    The snake's points and offsets are whole pixels, so x² + y² is an exact integer and its
    square root correctly rounded; glibc's ``hypot``, which guards against overflow that
    pixel vectors never reach, is not always correctly rounded and costs four times as much
    (a sixth of a greedy iteration, measured).
    """
    length = np.multiply(x, x)
    length += y * y
    return np.sqrt(length, out=length)


def continuity_energy(
    vectors: WindowVectors, mean_spacing: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """Equations 3–4: max(|d̄ − |v_i||, |d̄ − |v_{i+1}||), zeroed where it is ≤ 0.1·d̄.

    ``mean_spacing`` is d̄ per point (P,), the mean segment length of that point's snake.
    The zone of equal (zero) energy around the ideal spacing stops neighbours oscillating.
    ``out``: a (P, K) float64 array to write into (the greedy iteration reuses its buffers).
    """
    d = mean_spacing[:, None]
    deviation = np.abs(d - vectors.lengths)  # both vectors at once
    energy = np.maximum(deviation[0], deviation[1], out=out)
    energy *= energy > 0.1 * d  # e > t exactly when e − t > 0 (IEEE: no rounding to 0)
    return energy


def curvature_energy(vectors: WindowVectors, out: np.ndarray | None = None) -> np.ndarray:
    """Equation 5: |v_i/|v_i| − v_{i+1}/|v_{i+1}||², in [0, 4] (2 − 2·cos of the turn).

    For unit vectors |a − b|² = 2 − 2·a·b. A candidate on top of a neighbour has no
    direction; it gets the maximum, 4. ``out``: as for :func:`continuity_energy`.
    """
    back, forward = vectors.back, vectors.forward
    lengths = vectors.lengths[0] * vectors.lengths[1]
    energy = np.multiply(back[..., 0], forward[..., 0], out=out)
    energy += back[..., 1] * forward[..., 1]  # a·b
    energy *= 2.0
    directed = lengths > 0
    if directed.all():
        energy /= lengths
        return np.subtract(2.0, energy, out=energy)
    with np.errstate(divide='ignore', invalid='ignore'):
        energy /= lengths
    np.subtract(2.0, energy, out=energy)
    np.copyto(energy, 4.0, where=~directed)
    return energy


_LEFT_OF = np.array([1.0, -1.0])  # (dx, dy) · this, reversed: (dy, −dx), the left normal


def inward_normals(points: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """Unit bisector of ∠p_{i−1} p_i p_{i+1}, pointing to the object side (P, 2).

    The object is on the left of the direction of travel (y down: left of (dx, dy) is
    (dy, −dx)). Where the neighbours are collinear the bisector is the chord's normal.
    """
    to_neighbours = np.stack((prev - points, nxt - points))
    return inward_normals_of(to_neighbours, vector_length(to_neighbours), nxt - prev)


def inward_normals_of(
    to_neighbours: np.ndarray, distances: np.ndarray, chord: np.ndarray
) -> np.ndarray:
    """:func:`inward_normals` from what the greedy iteration has at hand.

    ``to_neighbours`` (2, P, 2) is p_{i−1} − p_i and p_{i+1} − p_i, ``distances`` (2, P)
    their lengths, ``chord`` (P, 2) p_{i+1} − p_{i−1}.
    """
    bisector = inward_directions_of(to_neighbours, distances, chord)
    length = vector_length(bisector)[:, None]
    if (length > 0).all():
        bisector /= length
        return bisector
    with np.errstate(divide='ignore', invalid='ignore'):
        bisector /= length
    np.copyto(bisector, 0.0, where=~(length > 0))
    return bisector


def inward_directions_of(
    to_neighbours: np.ndarray, distances: np.ndarray, chord: np.ndarray
) -> np.ndarray:
    """:func:`inward_normals_of` before its scaling to unit length (P, 2).

    The balloon needs only the side of the normal a candidate lies on, the sign of n·o,
    which the scale does not change: the greedy iteration skips the division.
    """
    if (distances > 0).all():
        bisector = to_neighbours[0] / distances[0][:, None]
        bisector += to_neighbours[1] / distances[1][:, None]
    else:  # a neighbour on top of the point: 0/0, no direction (then the chord's normal)
        with np.errstate(divide='ignore', invalid='ignore'):
            bisector = to_neighbours[0] / distances[0][:, None]
            bisector += to_neighbours[1] / distances[1][:, None]
        np.copyto(bisector, 0.0, where=np.isnan(bisector))
    left = chord[:, ::-1] * _LEFT_OF
    straight = vector_length(bisector) < 1e-9
    if straight.any():
        np.copyto(bisector, left, where=straight[:, None])
    side = bisector[:, 0] * left[:, 0]
    side += bisector[:, 1] * left[:, 1]
    np.negative(bisector, out=bisector, where=(side < 0)[:, None])
    return bisector


def classify_regions(object_fraction: np.ndarray, threshold: float) -> np.ndarray:
    """INSIDE when over ``threshold`` of the window is object colour, OUTSIDE under 1 − it."""
    region = (object_fraction > threshold).astype(np.int8)  # INSIDE 1, else EDGE 0
    np.copyto(region, OUTSIDE, where=object_fraction < 1.0 - threshold)
    return region


def balloon_energy(offsets: np.ndarray, normals: np.ndarray, regions: np.ndarray) -> np.ndarray:
    """The paper's balloon: ±1 by the side of the normal a candidate lies on, 0 on an EDGE.

    INSIDE: candidates on the object side +1, the others −1 (push outward); OUTSIDE the
    reverse (pull inward). Candidates on the tangent line itself (the current position
    among them) get 0. ``normals`` need not be unit vectors (the greedy iteration gives
    :func:`inward_directions_of`): only the sign of n·o counts.
    """
    # region · sign(n·o), +1 on the object side for INSIDE, computed as sign((region · n)·o):
    # region is −1, 0 or +1, and negation is exact. n·o is n_x·o_x + n_y·o_y, each product
    # rounded, not a matrix product: BLAS fuses multiply-adds where the CPU has them, which
    # gives a candidate on the tangent line (n·o exactly 0, e.g. n ∥ (1, 1) and o = (3, −3))
    # the sign of a rounding error, different on different machines. (Offsets of at most
    # 2 px, window ≤ 5, make both products exact: there the two ways agree.)
    scaled = regions[:, None] * normals  # (P, 2)
    side = np.multiply(scaled[:, :1], offsets[:, 0])  # (P, K)
    side += scaled[:, 1:] * offsets[:, 1]
    return np.sign(side, out=side)


def normalise_window(energy: np.ndarray, floor: float) -> np.ndarray:
    """(E − min) / max(max − min, floor) over each point's window: [0, 1]."""
    low = energy.min(axis=1, keepdims=True)
    spread = np.maximum(energy.max(axis=1, keepdims=True) - low, floor)
    return (energy - low) / spread


def normalise_image(gradient: np.ndarray, floor: float) -> np.ndarray:
    """Image term from the gradient magnitude g (E_image = −g): (g_min − g) / spread, in [−1, 0]."""
    low = gradient.min(axis=1, keepdims=True)
    spread = np.maximum(gradient.max(axis=1, keepdims=True) - low, floor)
    return (low - gradient) / spread


def normalise_windows(terms: np.ndarray, floors: np.ndarray, out: np.ndarray) -> np.ndarray:
    """:func:`normalise_window` of a (T, P, K) stack of terms at once, into ``out``.

    ``floors`` is (T, 1, 1). One reduction for all the terms instead of one per term (numpy's
    per-call overhead dominates at these sizes). The image term goes in as the gradient g:
    (g − g_min) / spread is exactly −(g_min − g) / spread, :func:`normalise_image`'s value
    negated (IEEE subtraction and division are symmetric in sign), so weigh it by −γ.
    """
    low = terms.min(axis=2, keepdims=True)
    spread = terms.max(axis=2, keepdims=True)
    spread -= low
    np.maximum(spread, floors, out=spread)
    np.subtract(terms, low, out=out)
    out /= spread
    return out
