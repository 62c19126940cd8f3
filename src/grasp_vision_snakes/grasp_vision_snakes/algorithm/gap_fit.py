"""The gap between two outlines that nearly touch, fitted across both edges at once.

:mod:`~grasp_vision_snakes.algorithm.subpixel` finds each edge on its own, from the colours
two pixels inside it and three past it. Where two objects come within a few pixels of each
other under real light that fails in the way contact cares most about: a round part's rim
away from the light is darker than its inside (it reads as part gap), the lens spreads the
strip of background between the two over both edges, and a pixel of the gap holds three
colours. The snakes then see the gap 0.5-0.7 px wider than it is, and jump across it when it
is under a pixel.

Here the profile of pixels along one image axis, from inside object A across the gap to
inside object B, is fitted whole. The scene along it is

    s(x) = A(x) for x < a,   g for a ≤ x < b,   B(x) for x ≥ b,

with A(x) and B(x) each object's colour continued as a straight line from three pixels well
inside it (the shading of a rim, to first order) and g the colour of the gap; the camera sees
s blurred by a Gaussian of σ and averaged over each pixel [k − ½, k + ½]:

    I_k = w_a,k · A_k + (1 − w_a,k − w_b,k) · g + w_b,k · B_k,
    w_a,k = H(a − k + ½) − H(a − k − ½),   w_b,k = H(k + ½ − b) − H(k − ½ − b),

H(u) = u Φ(u/σ) + σ φ(u/σ) the integral of the blurred step (H(u) = max(u, 0) for σ = 0).
The edges a and b minimise the squared error over every pixel and channel, found on a grid
(0.15 px, then 0.03 px round the best), the error of every (a, b) pair from one batched
matrix product (:mod:`gap_kernel` has the same as loops), with r = I − g, u(a) = w_a (A − g)
and v(b) = w_b (B − g),

    E(a, b) = |r|² − 2 r·u(a) − 2 r·v(b) + |u(a)|² + |v(b)|² + 2 u(a)·v(b).

g and σ are not fitted per profile: a gap under two pixels does not tell its own depth from
its width. g is the colour seen in the gap where it is wide (the tracker remembers it per
pair); σ is measured on such wide gaps (:func:`blur_errors`, the error of the best fit for
each candidate σ, summed over profiles and frames by the tracker).

Each edge is searched 1.5 px round where it starts, with its object's line two pixels inside
that. Where an outline can be pixels off, :func:`locate_gaps` first fits the same model on a
coarser grid 3 px either way, with the lines 3 px deeper, and gives the starts.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
import math

import numpy as np

#: The first pass (:func:`locate_gaps`) looks this far (px) either side of each start.
LOCATE_PX = 3.0
_LOCATE_STEP = 0.5
#: ... and an edge it finds less than this (px) from its start stays there.
LOCATE_KEEP_PX = 1.0
#: Pixels of a profile before the first object's edge and after the second's: room for the
#: first pass's colour lines, three pixels from two past its farthest edge.
MARGIN_PX = int(2 + LOCATE_PX + 3 + 1)
#: Each edge is searched this far (px) either side of where it starts.
SEARCH_PX = 1.5
_COARSE_STEP = 0.15
_FINE_STEP = 0.03
_FINE_HALF = 0.15
#: The colour line of each object is fitted on these pixels, counted inwards from the
#: pixel two whole pixels inside its starting edge.
_LINE_PIXELS = np.arange(3)
#: Candidate σ (px) the blur is measured among.
BLUR_CANDIDATES = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
_TABLE_HALF = 12.0
_TABLE_STEP = 1.0 / 256.0


def _normal_cdf(z: np.ndarray) -> np.ndarray:
    """Φ(z), by Abramowitz & Stegun 7.1.26 for erf (error under 1.5·10⁻⁷): numpy has no erf."""
    x = np.abs(z) / math.sqrt(2.0)
    t = 1.0 / (1.0 + 0.3275911 * x)
    poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (
        -1.453152027 + t * 1.061405429))))
    erf = 1.0 - poly * np.exp(-x * x)
    return 0.5 * (1.0 + np.sign(z) * erf)


@lru_cache(maxsize=256)
def _coverage_table(sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """(d, H(d + ½) − H(d − ½)) on a fine grid: the share of a pixel seen of what lies below
    an edge d px past its centre (module docstring; H the integral of the blurred step)."""
    d = np.arange(-_TABLE_HALF, _TABLE_HALF + _TABLE_STEP / 2, _TABLE_STEP)
    if sigma <= 0.0:
        return d, np.clip(d + 0.5, 0.0, 1.0)

    def integral(u: np.ndarray) -> np.ndarray:
        z = u / sigma
        return u * _normal_cdf(z) + sigma * np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi)

    return d, integral(d + 0.5) - integral(d - 0.5)


def coverage_below(edge: np.ndarray, centres: np.ndarray, sigma: float) -> np.ndarray:
    """Share of each pixel (centre ``centres``, 1 px wide) seen of what lies below ``edge``
    (x < edge), through a Gaussian blur of ``sigma`` px; broadcasts ``edge`` and ``centres``."""
    grid, values = _coverage_table(round(float(sigma), 2))  # to 0.01 px: a table each
    return np.interp(edge - centres, grid, values)  # 0 and 1 beyond the table's ends


def _colour_lines(profiles: np.ndarray, first: np.ndarray, direction: int) -> np.ndarray:
    """Each profile's object colour continued as a line (P, K, C), fitted by least squares
    on three pixels from ``first`` going ``direction`` (−1: towards pixel 0)."""
    count, length, _ = profiles.shape
    rows = np.arange(count)[:, None]
    at = first[:, None] + direction * _LINE_PIXELS[None]  # (P, 3)
    values = profiles[rows, np.clip(at, 0, length - 1)]  # (P, 3, C)
    mean = values.mean(axis=1)
    centred = _LINE_PIXELS - _LINE_PIXELS.mean()
    slope = (centred[None, :, None] * values).sum(axis=1) / (centred ** 2).sum()
    # slope is per pixel going inwards; the line outwards from ``first``'s group centre.
    offset = (np.arange(length)[None] - (first[:, None] + direction * _LINE_PIXELS.mean()))
    return mean[:, None] + (direction * offset)[..., None] * slope[:, None]


def _errors(profiles: np.ndarray, line_a: np.ndarray, line_b: np.ndarray, gap: np.ndarray,
            a: np.ndarray, b: np.ndarray, sigma: float) -> np.ndarray:
    """E(a, b) (P, NA, NB) for candidate edges ``a`` (P, NA) and ``b`` (P, NB)."""
    centres = np.arange(profiles.shape[1], dtype=np.float64)
    w_a = coverage_below(a[..., None], centres, sigma)  # (P, NA, K)
    w_b = 1.0 - coverage_below(b[..., None], centres, sigma)
    r = profiles - gap[:, None]  # (P, K, C)
    u = (w_a[..., None] * (line_a - gap[:, None])[:, None]).reshape(*a.shape, -1)
    v = (w_b[..., None] * (line_b - gap[:, None])[:, None]).reshape(*b.shape, -1)
    flat = r.reshape(len(r), 1, -1)
    ru = (u * flat).sum(axis=2)
    rv = (v * flat).sum(axis=2)
    uu = (u * u).sum(axis=2)
    vv = (v * v).sum(axis=2)
    cross = np.matmul(u, v.transpose(0, 2, 1))
    total = (flat * flat).sum(axis=2)  # (P, 1)
    error = (total - 2.0 * ru + uu)[:, :, None] + (vv - 2.0 * rv)[:, None, :] + 2.0 * cross
    return np.where(b[:, None, :] >= a[:, :, None], error, np.inf)


def grid_best(profiles: np.ndarray, line_a: np.ndarray, line_b: np.ndarray, gap: np.ndarray,
              a: np.ndarray, b: np.ndarray, sigma: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per profile, the candidate (a, b) with the least error E(a, b), and that error
    (each (P,)): the numpy reference of :func:`gap_kernel.grid_best`."""
    error = _errors(profiles, line_a, line_b, gap, a, b, sigma)
    flat = error.reshape(len(error), -1).argmin(axis=1)
    i, j = np.unravel_index(flat, error.shape[1:])
    rows = np.arange(len(error))
    return a[rows, i], b[rows, j], error[rows, i, j]


def coverage_table(sigma: float) -> tuple[float, float, np.ndarray]:
    """(first d, step, values) of the table :func:`coverage_below` interpolates in, for the
    compiled :func:`gap_kernel.grid_best`."""
    grid, values = _coverage_table(round(float(sigma), 2))
    return float(grid[0]), _TABLE_STEP, values


#: What finds each profile's best (a, b) on a grid: :func:`grid_best`'s signature.
GridSearch = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                       np.ndarray, float], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _reached(start_a: np.ndarray, start_b: np.ndarray, search: float, sigma: float,
             length: int) -> tuple[int, int]:
    """The pixels [low, high) of the profiles that edges searched ``search`` px from their
    starts can reach through the blur: those well inside either object are seen as its
    line whatever the edges, and add the same error to every (a, b)."""
    reach = search + 3.0 * sigma + 1.0
    low = max(int(np.floor(start_a.min() - reach)), 0)
    high = min(int(np.ceil(start_b.max() + reach)) + 1, length)
    return low, high


def locate_gaps(profiles: np.ndarray, start_a: np.ndarray, start_b: np.ndarray,
                gap: np.ndarray, sigma: float, search: GridSearch = grid_best
                ) -> tuple[np.ndarray, np.ndarray]:
    """Starts (a, b) for :func:`fit_gaps` where the outlines were up to ``LOCATE_PX`` off.

    :func:`fit_gaps` takes each object's colour line two pixels inside where its edge
    starts and searches ``SEARCH_PX`` round it: that fails where an outline is wrong by
    more, as when a narrow gap's shadow reads as part of the finger beside it (its colour is
    the finger's, darkened), or a snake holds the shaded rim inside a fingertip. This first
    pass fits the same model (module docstring) with the lines ``LOCATE_PX`` deeper inside
    and each edge searched ``LOCATE_PX`` either way on a 0.5 px grid. An edge it finds
    ``LOCATE_KEEP_PX`` or more from its start moves there; the others keep theirs, where
    the second pass, with the lines close to the edges, is more precise.
    """
    profiles = np.asarray(profiles, dtype=np.float64)
    start_a = np.asarray(start_a, dtype=np.float64)
    start_b = np.maximum(np.asarray(start_b, dtype=np.float64), start_a)
    gap = np.asarray(gap, dtype=np.float64)
    line_a = _colour_lines(profiles, np.floor(start_a - 2.0 - LOCATE_PX).astype(np.intp), -1)
    line_b = _colour_lines(profiles, np.ceil(start_b + 2.0 + LOCATE_PX).astype(np.intp), +1)
    low, high = _reached(start_a, start_b, LOCATE_PX, sigma, profiles.shape[1])
    profiles, line_a, line_b = (x[:, low:high] for x in (profiles, line_a, line_b))
    offsets = np.arange(-LOCATE_PX, LOCATE_PX + _LOCATE_STEP / 2, _LOCATE_STEP)
    found_a, found_b, _ = search(profiles, line_a, line_b, gap,
                                 start_a[:, None] - low + offsets,
                                 start_b[:, None] - low + offsets, sigma)
    found_a, found_b = found_a + low, found_b + low
    moved_a = np.where(np.abs(found_a - start_a) >= LOCATE_KEEP_PX, found_a, start_a)
    moved_b = np.where(np.abs(found_b - start_b) >= LOCATE_KEEP_PX, found_b, start_b)
    return moved_a, np.maximum(moved_b, moved_a)


def fit_gaps(profiles: np.ndarray, start_a: np.ndarray, start_b: np.ndarray,
             gap: np.ndarray, sigma: float, search: GridSearch = grid_best
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges ``a`` and ``b`` (P,) of each profile, and the squared error of the fit (P,).

    ``profiles`` (P, K, C): pixel k of profile p at position k, object A on the low side,
    B on the high; ``start_a``, ``start_b`` (P,): where each edge is thought to be (at
    least ``MARGIN_PX`` from the profile's ends); ``gap`` (P, C): the colour of the
    background between them; ``sigma``: the camera's blur, px. Each edge moves at most
    ``SEARCH_PX``; b ≥ a (a = b: touching). ``search``: :func:`grid_best` or its compiled
    twin.
    """
    profiles = np.asarray(profiles, dtype=np.float64)
    start_a = np.asarray(start_a, dtype=np.float64)
    start_b = np.maximum(np.asarray(start_b, dtype=np.float64), start_a)
    gap = np.asarray(gap, dtype=np.float64)
    inner_a = np.floor(start_a - 2.0).astype(np.intp)
    inner_b = np.ceil(start_b + 2.0).astype(np.intp)
    line_a = _colour_lines(profiles, inner_a, -1)
    line_b = _colour_lines(profiles, inner_b, +1)
    low, high = _reached(start_a, start_b, SEARCH_PX + _FINE_HALF, sigma, profiles.shape[1])
    profiles, line_a, line_b = (x[:, low:high] for x in (profiles, line_a, line_b))
    start_a, start_b = start_a - low, start_b - low
    offsets = np.arange(-SEARCH_PX, SEARCH_PX + _COARSE_STEP / 2, _COARSE_STEP)
    a, b = start_a[:, None] + offsets, start_b[:, None] + offsets
    best_a, best_b, _ = search(profiles, line_a, line_b, gap, a, b, sigma)
    fine = np.arange(-_FINE_HALF, _FINE_HALF + _FINE_STEP / 2, _FINE_STEP)
    a, b = best_a[:, None] + fine, best_b[:, None] + fine
    best_a, best_b, error = search(profiles, line_a, line_b, gap, a, b, sigma)
    return best_a + low, best_b + low, error


def blur_errors(profiles: np.ndarray, start_a: np.ndarray, start_b: np.ndarray,
                gap: np.ndarray, candidates: tuple[float, ...] = BLUR_CANDIDATES,
                search: GridSearch = grid_best) -> np.ndarray:
    """The summed squared error of the best fit of every profile, for each candidate σ
    (len(candidates),): the smallest is the camera's blur, on profiles whose gap is wide
    enough to show both edges apart (the caller takes 3.5 px and more)."""
    return np.array([fit_gaps(profiles, start_a, start_b, gap, s, search)[2].sum()
                     for s in candidates])


def blur_from_errors(errors: np.ndarray, candidates: tuple[float, ...] = BLUR_CANDIDATES
                     ) -> float:
    """σ at the minimum of the errors over the candidates, refined by a parabola through
    the smallest and its two neighbours (the candidates evenly spaced)."""
    errors = np.asarray(errors, dtype=np.float64)
    i = int(np.argmin(errors))
    if 0 < i < len(errors) - 1:
        left, mid, right = errors[i - 1:i + 2]
        curvature = left - 2.0 * mid + right
        if curvature > 0:
            step = candidates[1] - candidates[0]
            return float(candidates[i] + 0.5 * step * (left - right) / curvature)
    return float(candidates[i])
