"""Snake contours: turning, resampling, folds and self-intersections (paper, section IV-A).

The basic polygon geometry (validation, winding, area, inside tests, segment intersection)
is :mod:`grasp_common.polygons`, shared with the simulator and the supervisor; this module
holds what only a snake needs: keeping its points spaced, refusing folds, finding crossings.
"""

from __future__ import annotations

import functools
from typing import cast

import numpy as np

from grasp_common.polygons import (
    Points,
    following,
    preceding,
    segments_intersect,
    vector_length,
)


def turn_cosine(incoming: np.ndarray, outgoing: np.ndarray) -> np.ndarray:
    """cos of the turn between (..., 2) direction vectors; −1 where one of them is zero."""
    return _turn_cosine(incoming, outgoing, vector_length(incoming) * vector_length(outgoing))


def _turn_cosine(incoming: np.ndarray, outgoing: np.ndarray, norms: np.ndarray,
                 directed: bool | None = None) -> np.ndarray:
    """:func:`turn_cosine` given norms = |incoming|·|outgoing| (a caller may have them), and
    ``directed``, whether they are all positive, if the caller knows."""
    dot = incoming[..., 0] * outgoing[..., 0] + incoming[..., 1] * outgoing[..., 1]
    if directed is None:
        directed = bool((norms > 0).all())
    if directed:  # the common case: no zero vector, no errstate (it costs a few us)
        return dot / norms
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(norms > 0, dot / norms, -1.0)


def segment_lengths(points: Points) -> np.ndarray:
    """Length of segment i, from point i to point i + 1 (closing segment last)."""
    return vector_length(following(points) - points)


def resample(points: Points, min_length: float, max_length: float) -> Points:
    """Insert and remove points so that every segment lies in [min_length, max_length].

    Short segments go first (:func:`remove_short_segments`), then every segment longer than
    ``max_length`` is split evenly (points on a segment cannot make the contour cross itself).
    Never leaves fewer than 3 points; a segment whose removal would make the contour cross
    itself is kept, so the bounds hold wherever the contour allows.
    """
    if not 0 < min_length * 2 <= max_length:
        raise ValueError(f'need 0 < 2 * min_length <= max_length, got {min_length}, {max_length}')
    points = np.asarray(points, dtype=np.float64)
    lengths = segment_lengths(points)
    # The common case, every segment already within bounds: nothing to remove or split (the
    # two passes below would each measure the segments again to find that out).
    if len(points) and lengths.min() >= min_length and lengths.max() <= max_length:
        return points
    return split_long_segments(remove_short_segments(points, min_length), max_length)


def _chord_crosses(points: Points, before: int, after: int) -> bool:
    """Would the chord points[before] → points[after] cross a segment not touching them?"""
    n = len(points)
    starts, ends = points, following(points)
    hits = segments_intersect(points[before][None], points[after][None], starts, ends)
    index = np.arange(n)
    touching = np.isin(index, [before, after]) | np.isin((index + 1) % n, [before, after])
    return bool((hits & ~touching).any())


def remove_short_segments(points: Points, min_length: float) -> Points:
    """Drop points until no segment is shorter than ``min_length`` (or 3 points are left).

    The shortest segment goes first: of its two endpoints, the one whose removal leaves the
    shorter chord between its neighbours is dropped, unless that chord would cross the
    contour (then the other one, or neither).
    """
    points = np.asarray(points, dtype=np.float64)
    kept: set[tuple[float, ...]] = set()  # segments that cannot go (by their endpoints)
    while len(points) > 3:
        lengths = segment_lengths(points)
        if lengths.min() >= min_length:  # the common case, without the scan below
            break
        order = np.argsort(lengths)
        shortest = next((int(i) for i in order if lengths[i] < min_length
                         and tuple(points[i]) + tuple(points[(i + 1) % len(points)]) not in kept),
                        None)
        if shortest is None:
            break
        n = len(points)
        a, b = shortest, (shortest + 1) % n
        options = sorted(
            [(a, (a - 1) % n, b), (b, a, (b + 1) % n)],
            key=lambda option: vector_length(points[option[2]] - points[option[1]]),
        )
        for victim, before, after in options:
            if not _chord_crosses(points, before, after):
                points = np.delete(points, victim, axis=0)
                break
        else:
            kept.add(tuple(points[a]) + tuple(points[b]))
    return points


def split_long_segments(points: Points, max_length: float) -> Points:
    """Split every segment longer than ``max_length`` into equal pieces (vectorised)."""
    lengths = segment_lengths(points)
    if not len(points) or lengths.max() <= max_length:  # every ⌈L / max⌉ is 1: the usual case
        return points
    return _split_segments(points, np.maximum(np.ceil(lengths / max_length).astype(int), 1))


def split_curved_segments(points: Points, max_sagitta: float,
                          noise_turn: float = 0.25) -> Points:
    """Split segments where the contour bends, so that no chord strays ``max_sagitta`` px
    from the arc it stands for.

    The curvature at a point is the turn (radians) between the chords to its second
    neighbours on either side, over their mean length: chords of two segments, so that the
    rounding of whole-pixel points (±0.5 px) turns them by less than ``noise_turn`` (0.25
    rad) on a straight side, which counts as straight. A segment of length L on an arc of
    curvature κ is κ·L²/8 from it, so it gets ⌈L·√(κ / (8·max_sagitta))⌉ equal pieces, with
    κ the larger of its two ends'.
    """
    if max_sagitta <= 0:
        raise ValueError(f'max_sagitta must be positive, got {max_sagitta}')
    if len(points) < 5:
        return points
    # The chords to the second neighbours: back p_i − p_{i−2} (np.roll by 2, in one
    # concatenate), and ahead p_{i+2} − p_i, which is back two points on.
    back = points - np.concatenate((points[-2:], points[:-2]))
    ahead = np.concatenate((back[2:], back[:2]))
    back_length = vector_length(back)
    ahead_length = np.concatenate((back_length[2:], back_length[:2]))
    norms = back_length * ahead_length
    directed = (norms > 0).all()  # no chord of length 0: no 0/0 below (the usual case)
    cosine = _turn_cosine(back, ahead, norms, directed)
    turn = np.arccos(np.minimum(np.maximum(cosine, -1.0), 1.0))
    turn[turn < noise_turn] = 0.0
    span = 0.5 * (back_length + ahead_length)
    if directed:  # then every span is positive too
        curvature = turn / span
    else:
        curvature = np.where(span > 0, turn / np.where(span > 0, span, 1.0), 0.0)
    curvature = np.maximum(curvature, following(curvature))  # both ends of each segment
    segments = following(points) - points
    lengths = vector_length(segments)
    pieces = np.ceil(lengths * np.sqrt(curvature / (8.0 * max_sagitta)) - 1e-9).astype(int)
    return _split_segments(points, np.maximum(pieces, 1), segments)


def _split_segments(points: Points, pieces: np.ndarray,
                    segments: np.ndarray | None = None) -> Points:
    """Segment i (point i to i + 1) cut into ``pieces[i]`` equal parts; ``segments``, the
    vectors p_{i+1} − p_i, if the caller has them."""
    if not len(pieces) or pieces.max() == 1:  # pieces are ≥ 1: all 1, nothing to split
        return points
    if segments is None:
        segments = following(points) - points
    owner = np.arange(len(points)).repeat(pieces)  # (methods: np.repeat's wrapper costs)
    ends = pieces.cumsum()
    fraction = (np.arange(ends[-1]) - (ends - pieces)[owner]) / pieces[owner]
    # (next − point)[owner] is next[owner] − point[owner]: one gather fewer.
    return points[owner] + fraction[:, None] * segments[owner]


def remove_folds(points: Points, max_turn_degrees: float = 120.0) -> Points:
    """Drop spike points, where the contour turns back by more than ``max_turn_degrees``.

    Removes every other such point per call (never two neighbours at once) and never goes
    below 3 points.
    """
    incoming = points - preceding(points)
    outgoing = following(incoming)  # point i → i + 1 is the incoming segment of point i + 1
    lengths = vector_length(incoming)
    cosines = _turn_cosine(incoming, outgoing, lengths * following(lengths))
    spikes = cosines < _cos_degrees(max_turn_degrees)
    if not spikes.any():  # the common case: no spike, nothing to drop
        return points
    spikes &= ~preceding(spikes)
    if not spikes.any() or len(points) - spikes.sum() < 3:
        return points
    return points[~spikes]


@functools.lru_cache(maxsize=16)
def _cos_degrees(degrees: float) -> float:
    """np.cos(np.radians(degrees)), once per value (numpy's scalar calls cost ~1 us each)."""
    return float(np.cos(np.radians(degrees)))


def resample_evenly(points: Points, count: int) -> Points:
    """``count`` points evenly spaced along the closed contour (arc length)."""
    closed = np.vstack([points, points[:1]])
    cumulative = np.concatenate([[0.0], np.cumsum(segment_lengths(points))])
    targets = np.linspace(0.0, cumulative[-1], count, endpoint=False)
    x = np.interp(targets, cumulative, closed[:, 0])
    y = np.interp(targets, cumulative, closed[:, 1])
    return np.column_stack([x, y])


def self_intersecting_segments(points: Points) -> np.ndarray:
    """Boolean (N,) mask of segments that cross a non-adjacent segment of the polygon."""
    n = len(points)
    start, end = points, following(points)
    hits = segments_intersect(start[:, None], end[:, None], start[None], end[None])
    index = np.arange(n)
    gap = np.abs(index[:, None] - index[None])
    adjacent = (gap <= 1) | (gap == n - 1)
    hits &= ~adjacent
    # (N, N) reduced along an axis: an array, not the scalar numpy's stubs also allow.
    return cast(np.ndarray, hits.any(axis=1))


