"""Synthetic test images of uniformly coloured objects, with their true outlines.

For tests and benchmarks of the tracker: each ``draw_*`` function renders one object on a
neutral grey background and returns ``(rgb, outline)``, an (H, W, 3) uint8 RGB image and the
object's true outline as an (N, 2) float array of (x, y) points in the tracker's winding
(object on the left of the direction of travel, y down: see :mod:`grasp_vision_snakes.geometry`).

Coordinates are the tracker's: pixel (x, y) is the square centred on the integer point (x, y),
so a boundary at x = 10.5 lies exactly between pixels 10 and 11. Edges are anti-aliased: every
pixel gets the share of its area that the object covers (estimated on a ``supersample`` ×
``supersample`` sub-pixel grid), so the edge lies where the outline says to a small fraction
of a pixel. Optional Gaussian noise is added per channel, deterministic for a given ``seed``.

Also: :func:`iou` (intersection over union of two polygons, or a polygon and a mask) and
:func:`mean_boundary_distance` (how far a snake's points lie from a true outline).
Pure numpy and OpenCV, no ROS.
"""

from __future__ import annotations

import cv2
import numpy as np

from grasp_vision_snakes.geometry import object_on_left

BACKGROUND = (128, 128, 128)  # neutral grey: no hue, so it never passes for a coloured object
DEFAULT_SIZE = (240, 180)  # (width, height)


def disc_outline(centre, radius: float, count: int = 256) -> np.ndarray:
    """``count`` points on the circle (a polygon of 256 points is off it by < 0.01 px at r=100)."""
    return ellipse_outline(centre, (radius, radius), 0.0, count)


def ellipse_outline(centre, semi_axes, angle_degrees: float = 0.0, count: int = 64) -> np.ndarray:
    """``count`` points on an ellipse with semi-axes (a, b), a along x rotated by the angle."""
    t = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
    a, b = semi_axes
    x, y = a * np.cos(t), b * np.sin(t)
    c, s = np.cos(np.radians(angle_degrees)), np.sin(np.radians(angle_degrees))
    points = np.column_stack([c * x - s * y, s * x + c * y]) + np.asarray(centre, float)
    return object_on_left(points)


def square_outline(centre, side: float, angle_degrees: float = 0.0) -> np.ndarray:
    """The 4 corners of a square of ``side`` px around ``centre``, rotated by the angle."""
    h = side / 2.0
    corners = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    c, s = np.cos(np.radians(angle_degrees)), np.sin(np.radians(angle_degrees))
    rotated = corners @ np.array([[c, s], [-s, c]])
    return object_on_left(rotated + np.asarray(centre, float))


def l_shape_outline(corner, size: float, thickness: float) -> np.ndarray:
    """An L: a vertical bar and a horizontal bar along the bottom, both ``thickness`` wide.

    ``corner`` is the top-left (x, y) of the L's bounding box, ``size`` its width and height.
    """
    x0, y0 = np.asarray(corner, float)
    t, s = thickness, size
    points = np.array([
        [x0, y0], [x0 + t, y0], [x0 + t, y0 + s - t], [x0 + s, y0 + s - t],
        [x0 + s, y0 + s], [x0, y0 + s],
    ])
    return object_on_left(points)


def coverage(outline: np.ndarray, shape: tuple[int, int], supersample: int = 8) -> np.ndarray:
    """float32 (h, w): the share of each pixel's area inside the polygon ``outline``."""
    h, w = shape
    outline = np.asarray(outline, float)
    share = np.zeros((h, w), np.float32)
    # Only the polygon's bounding box (plus a pixel) needs the fine grid.
    x0, y0 = np.clip(np.floor(outline.min(axis=0)).astype(int) - 1, 0, [w, h])
    x1, y1 = np.clip(np.ceil(outline.max(axis=0)).astype(int) + 2, 0, [w, h])
    if x1 <= x0 or y1 <= y0:
        return share
    box_w, box_h = x1 - x0, y1 - y0
    fine = _fine_mask(outline - [x0, y0], (box_h * supersample, box_w * supersample), supersample)
    share[y0:y1, x0:x1] = cv2.resize(fine.astype(np.float32), (box_w, box_h),
                                     interpolation=cv2.INTER_AREA)
    return share


def render(
    outline: np.ndarray,
    colour,
    size: tuple[int, int] = DEFAULT_SIZE,
    background=BACKGROUND,
    noise_sigma: float = 0.0,
    seed: int = 0,
    supersample: int = 8,
) -> np.ndarray:
    """uint8 RGB image (height, width, 3) of ``outline`` filled with ``colour`` (R, G, B).

    ``size`` is (width, height). Anti-aliased edges; Gaussian noise of ``noise_sigma`` grey
    levels per channel, reproducible through ``seed``.
    """
    width, height = size
    share = coverage(outline, (height, width), supersample)[..., None]
    image = (1.0 - share) * np.asarray(background, float) + share * np.asarray(colour, float)
    if noise_sigma > 0:
        image = image + np.random.default_rng(seed).normal(0.0, noise_sigma, image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def draw_disc(
    centre, radius: float, colour, size=DEFAULT_SIZE, background=BACKGROUND,
    noise_sigma: float = 0.0, seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """A disc: (rgb, true outline of 256 points)."""
    outline = disc_outline(centre, radius)
    return render(outline, colour, size, background, noise_sigma, seed), outline


def draw_square(
    centre, side: float, colour, angle_degrees: float = 0.0, size=DEFAULT_SIZE,
    background=BACKGROUND, noise_sigma: float = 0.0, seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """A square, optionally rotated: (rgb, its 4 corners)."""
    outline = square_outline(centre, side, angle_degrees)
    return render(outline, colour, size, background, noise_sigma, seed), outline


def draw_l_shape(
    corner, size_px: float, thickness: float, colour, size=DEFAULT_SIZE,
    background=BACKGROUND, noise_sigma: float = 0.0, seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """An L-shape (see :func:`l_shape_outline`): (rgb, its 6 corners)."""
    outline = l_shape_outline(corner, size_px, thickness)
    return render(outline, colour, size, background, noise_sigma, seed), outline


def iou(polygon_a: np.ndarray, b: np.ndarray, shape: tuple[int, int],
        supersample: int = 4) -> float:
    """Intersection over union of polygon ``polygon_a`` and ``b`` on an image of ``shape`` (h, w).

    ``b`` is either a second polygon ((N, 2) float points; both are then rasterised on a
    ``supersample``-times finer grid) or a bool or uint8 mask of ``shape`` (nonzero = inside;
    ``polygon_a`` is then rasterised at pixel resolution, a pixel inside when its centre is).
    """
    b = np.asarray(b)
    if b.shape == tuple(shape) and b.dtype in (np.bool_, np.uint8):
        first = _fine_mask(polygon_a, tuple(shape), 1)
        second = b > 0
    else:
        fine = (shape[0] * supersample, shape[1] * supersample)
        first = _fine_mask(polygon_a, fine, supersample)
        second = _fine_mask(b, fine, supersample)
    union = np.count_nonzero(first | second)
    return np.count_nonzero(first & second) / union if union else 0.0


def _fine_mask(polygon: np.ndarray, fine_shape: tuple[int, int], supersample: int) -> np.ndarray:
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
    toggles = np.bincount(row * (width + 1) + first_right, minlength=height * (width + 1))
    toggles = (toggles % 2).astype(np.uint8).reshape(height, width + 1)
    return np.bitwise_xor.accumulate(toggles, axis=1)[:, :width].astype(bool)


def boundary_distances(points: np.ndarray, true_outline: np.ndarray) -> np.ndarray:
    """(M,) distance from each of ``points`` to the closed polygon ``true_outline``.

    The distance to the nearest point of any of its segments (not just of its vertices).
    """
    points = np.asarray(points, float)
    start = np.asarray(true_outline, float)
    direction = np.roll(start, -1, axis=0) - start
    offset = points[:, None, :] - start[None]
    length2 = np.einsum('nk,nk->n', direction, direction)
    with np.errstate(divide='ignore', invalid='ignore'):
        t = np.where(length2 > 0, np.einsum('mnk,nk->mn', offset, direction) / length2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    nearest = start[None] + t[..., None] * direction[None]
    return np.hypot(*(points[:, None, :] - nearest).transpose(2, 0, 1)).min(axis=1)


def mean_boundary_distance(polygon: np.ndarray, true_outline: np.ndarray) -> float:
    """Mean over the points of ``polygon`` (a snake) of their distance to ``true_outline``."""
    return float(boundary_distances(polygon, true_outline).mean())
