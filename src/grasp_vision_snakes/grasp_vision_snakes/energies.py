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

import numpy as np

from grasp_vision_snakes.geometry import vector_length

INSIDE, EDGE, OUTSIDE = 1, 0, -1


def window_offsets(window: int) -> np.ndarray:
    """(K, 2) integer offsets of a window×window search window, (0, 0) first.

    Ordered by distance from the centre, so that among equal energies the smallest move
    wins (``argmin`` takes the first): a point that has nothing to gain stays put.
    """
    if window < 3 or window % 2 == 0:
        raise ValueError(f'window must be odd and at least 3, got {window}')
    half = window // 2
    ys, xs = np.mgrid[-half:half + 1, -half:half + 1]
    offsets = np.column_stack([xs.ravel(), ys.ravel()]).astype(np.float64)
    order = np.lexsort((offsets[:, 0], offsets[:, 1], np.hypot(offsets[:, 0], offsets[:, 1])))
    return offsets[order]


@dataclass(frozen=True)
class WindowVectors:
    """The paper's vectors for every candidate: v_i = c − p_{i−1}, v_{i+1} = p_{i+1} − c."""

    back: np.ndarray  # (P, K, 2) v_i
    forward: np.ndarray  # (P, K, 2) v_{i+1}
    back_length: np.ndarray  # (P, K) |v_i|
    forward_length: np.ndarray  # (P, K) |v_{i+1}|

    @classmethod
    def of(cls, candidates: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> WindowVectors:
        back = candidates - prev[:, None, :]
        forward = nxt[:, None, :] - candidates
        return cls(back, forward, vector_length(back), vector_length(forward))


def continuity_energy(vectors: WindowVectors, mean_spacing: np.ndarray) -> np.ndarray:
    """Equations 3–4: max(|d̄ − |v_i||, |d̄ − |v_{i+1}||), zeroed where it is ≤ 0.1·d̄.

    ``mean_spacing`` is d̄ per point (P,), the mean segment length of that point's snake.
    The zone of equal (zero) energy around the ideal spacing stops neighbours oscillating.
    """
    d = mean_spacing[:, None]
    energy = np.maximum(np.abs(d - vectors.back_length), np.abs(d - vectors.forward_length))
    return np.where(energy - 0.1 * d > 0.0, energy, 0.0)


def curvature_energy(vectors: WindowVectors) -> np.ndarray:
    """Equation 5: |v_i/|v_i| − v_{i+1}/|v_{i+1}||², in [0, 4] (2 − 2·cos of the turn).

    For unit vectors |a − b|² = 2 − 2·a·b. A candidate on top of a neighbour has no
    direction; it gets the maximum, 4.
    """
    back, forward = vectors.back, vectors.forward
    lengths = vectors.back_length * vectors.forward_length
    dot = back[..., 0] * forward[..., 0] + back[..., 1] * forward[..., 1]
    with np.errstate(divide='ignore', invalid='ignore'):
        energy = 2.0 - 2.0 * dot / lengths
    return np.where(lengths > 0, energy, 4.0)


def inward_normals(points: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """Unit bisector of ∠p_{i−1} p_i p_{i+1}, pointing to the object side (P, 2).

    The object is on the left of the direction of travel (y down: left of (dx, dy) is
    (dy, −dx)). Where the neighbours are collinear the bisector is the chord's normal.
    """
    to_prev = prev - points
    to_next = nxt - points
    with np.errstate(divide='ignore', invalid='ignore'):
        bisector = np.nan_to_num(
            to_prev / vector_length(to_prev)[:, None] + to_next / vector_length(to_next)[:, None]
        )
    chord = nxt - prev
    left = np.column_stack([chord[:, 1], -chord[:, 0]])
    straight = vector_length(bisector) < 1e-9
    bisector[straight] = left[straight]
    side = bisector[:, 0] * left[:, 0] + bisector[:, 1] * left[:, 1]
    bisector[side < 0] *= -1.0
    length = vector_length(bisector)[:, None]
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(length > 0, bisector / length, 0.0)


def classify_regions(object_fraction: np.ndarray, threshold: float) -> np.ndarray:
    """INSIDE when over ``threshold`` of the window is object colour, OUTSIDE under 1 − it."""
    region = np.full(object_fraction.shape, EDGE, dtype=np.int8)
    region[object_fraction > threshold] = INSIDE
    region[object_fraction < 1.0 - threshold] = OUTSIDE
    return region


def balloon_energy(offsets: np.ndarray, normals: np.ndarray, regions: np.ndarray) -> np.ndarray:
    """The paper's balloon: ±1 by the side of the normal a candidate lies on, 0 on an EDGE.

    INSIDE: candidates on the object side +1, the others −1 (push outward); OUTSIDE the
    reverse (pull inward). Candidates on the tangent line itself (the current position
    among them) get 0.
    """
    side = np.sign(normals @ offsets.T)  # (P, K): +1 on the object side
    return regions[:, None].astype(np.float64) * side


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
