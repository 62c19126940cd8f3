"""Closed polygons in pixel coordinates: validation, winding, area, inside, intersection.

The one implementation of the workspace's plane geometry (the tracker, the simulator, the
contact monitor and the supervisor all use it). Coordinates are (x, y) floats, x to the
right and y down, the first point not repeated. The winding convention is the paper's:
traversing the points in order, the object lies on the left of the direction of travel *as
seen on the screen*. With y pointing down that is a visually counter-clockwise order, whose
shoelace area (:func:`signed_area`) is negative. Pure numpy, vectorised over all points or
segment pairs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

Points = np.ndarray  # (N, 2) float64, (x, y)


def following(values: np.ndarray) -> np.ndarray:
    """values[i + 1] for every i, the first after the last: ``np.roll(values, -1, axis=0)``.

    The same array, several times cheaper than np.roll on a snake's few points (these run
    every frame on every snake).
    """
    return np.concatenate((values[1:], values[:1]))


def preceding(values: np.ndarray) -> np.ndarray:
    """values[i − 1] for every i, the last before the first: ``np.roll(values, 1, axis=0)``."""
    return np.concatenate((values[-1:], values[:-1]))


class InvalidPolygonError(ValueError):
    """A polygon that cannot be a snake: too few points, NaN, or no area."""


def as_polygon(points: ArrayLike, min_points: int = 3) -> Points:
    """Validate and copy ``points`` (any (N, 2) or flat [x0, y0, x1, y1, ...] sequence).

    Repeated consecutive points (and a repeated first point at the end) are dropped.
    Raises :class:`InvalidPolygonError` with the reason.
    """
    array = np.asarray(points, dtype=np.float64)
    if array.ndim == 1:
        if array.size % 2:
            raise InvalidPolygonError(f'a flat polygon needs an even count, got {array.size}')
        array = array.reshape(-1, 2)
    if array.ndim != 2 or array.shape[1] != 2:
        raise InvalidPolygonError(f'polygon must be (N, 2) points, got shape {array.shape}')
    if not np.all(np.isfinite(array)):
        raise InvalidPolygonError('polygon has NaN or infinite coordinates')
    given = len(array)
    if given:
        distinct = array[np.any(array != preceding(array), axis=1)]
        # all points equal: each equals its predecessor, yet one distinct point is left
        array = distinct if len(distinct) else array[:1]
    if len(array) < min_points:
        repeats = f' ({given} given, repeats dropped)' if given != len(array) else ''
        raise InvalidPolygonError(
            f'polygon needs at least {min_points} distinct points, got {len(array)}{repeats}'
        )
    if abs(signed_area(array)) < 1e-6:
        raise InvalidPolygonError('polygon has no area (its points are collinear)')
    return array.copy()


def signed_area(points: Points) -> float:
    """Shoelace area; negative for the tracker's winding (object on the left, y down)."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, following(y)) - np.dot(following(x), y))


def centroid(points: Points) -> np.ndarray:
    """Area centroid of the polygon (the mean of its points where it has no area)."""
    x, y = points[:, 0], points[:, 1]
    nxt = following(points)
    xn, yn = nxt[:, 0], nxt[:, 1]
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-9:
        return points.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def object_size(points: Points) -> float:
    """An object's size in px: √ of its bounding box's area (at least 1): what the histogram
    appearance scales its bands, search regions and deformation limits by."""
    low, high = points.min(axis=0), points.max(axis=0)
    return float(np.sqrt(max(float((high - low).prod()), 1.0)))


def object_on_left(points: Points) -> Points:
    """The same polygon in the tracker's winding (reversed when it was the other way)."""
    return points[::-1].copy() if signed_area(points) > 0 else points


def vector_length(vectors: np.ndarray) -> np.ndarray:
    """|v| of (..., 2) vectors (np.hypot: much cheaper than np.linalg.norm on small arrays)."""
    return np.hypot(vectors[..., 0], vectors[..., 1])


def bounding_box(points: Points) -> tuple[float, float, float, float]:
    """(x_min, y_min, x_max, y_max)."""
    low, high = np.min(points, axis=0), np.max(points, axis=0)
    return (float(low[0]), float(low[1]), float(high[0]), float(high[1]))


def boxes_apart(a: tuple[float, ...], b: tuple[float, ...], margin: float = 0.0) -> bool:
    """True when two bounding boxes (x_min, y_min, x_max, y_max) are more than ``margin``
    apart: the cheap test before an exact one."""
    return (a[2] + margin < b[0] or b[2] + margin < a[0]
            or a[3] + margin < b[1] or b[3] + margin < a[1])


def _cross(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray) -> np.ndarray:
    return ax * by - ay * bx


def segments_intersect(
    a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray
) -> np.ndarray:
    """Whether segments a0→a1 and b0→b1 intersect (touching and collinear overlap count).

    Broadcasts over leading dimensions, so (N, 1, 2) against (1, M, 2) tests all pairs.
    Each segment's endpoints lie on both sides of (or on) the other's line; for collinear
    segments, where that always holds, their bounding boxes must overlap too.
    """
    ax0, ay0, ax1, ay1 = a0[..., 0], a0[..., 1], a1[..., 0], a1[..., 1]
    bx0, by0, bx1, by1 = b0[..., 0], b0[..., 1], b1[..., 0], b1[..., 1]
    dax, day, dbx, dby = ax1 - ax0, ay1 - ay0, bx1 - bx0, by1 - by0
    d1 = _cross(dbx, dby, ax0 - bx0, ay0 - by0)
    d2 = _cross(dbx, dby, ax1 - bx0, ay1 - by0)
    d3 = _cross(dax, day, bx0 - ax0, by0 - ay0)
    d4 = _cross(dax, day, bx1 - ax0, by1 - ay0)
    straddle = (d1 * d2 <= 0) & (d3 * d4 <= 0)
    boxes = (
        (np.minimum(ax0, ax1) <= np.maximum(bx0, bx1))
        & (np.minimum(bx0, bx1) <= np.maximum(ax0, ax1))
        & (np.minimum(ay0, ay1) <= np.maximum(by0, by1))
        & (np.minimum(by0, by1) <= np.maximum(ay0, ay1))
    )
    return straddle & boxes


def points_in_polygon(points: np.ndarray, polygon: Points) -> np.ndarray:
    """Even-odd rule, vectorised: which of ``points`` (M, 2) lie inside ``polygon``."""
    x, y = points[:, 0:1], points[:, 1:2]
    x0, y0 = polygon[:, 0], polygon[:, 1]
    x1, y1 = following(x0), following(y0)
    straddles = (y0 > y) != (y1 > y)
    with np.errstate(divide='ignore', invalid='ignore'):
        crossing_x = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return np.count_nonzero(straddles & (x < crossing_x), axis=1) % 2 == 1


def supersampled_mask(polygon: Points, fine_shape: tuple[int, int],
                      supersample: int) -> np.ndarray:
    """bool mask of ``polygon`` on a grid ``supersample`` times finer than the pixels.

    A fine cell is inside when its centre is (even-odd rule, exact: a scanline fill, with no
    rasteriser's rounding). Cell J of pixel x covers [x − ½ + j/s, x − ½ + (j+1)/s] with
    j = J − x·s, so polygon point p lies at (p + ½)·s − ½ in cell coordinates.
    """
    points = (np.asarray(polygon, float) + 0.5) * supersample - 0.5
    height, width = fine_shape
    x0, y0 = points[:, 0], points[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    rows = np.arange(height)[:, None]
    row, edge = np.nonzero((y0 > rows) != (y1 > rows))
    crossing = x0[edge] + (row - y0[edge]) * (x1[edge] - x0[edge]) / (y1[edge] - y0[edge])
    # Each crossing toggles inside/outside for every cell whose centre lies right of it.
    first_right = np.clip(np.floor(crossing).astype(np.intp) + 1, 0, width)
    toggles: np.ndarray = np.bincount(row * (width + 1) + first_right,
                                      minlength=height * (width + 1))
    toggles = (toggles % 2).astype(np.uint8).reshape(height, width + 1)
    return np.bitwise_xor.accumulate(toggles, axis=1)[:, :width].astype(bool)
