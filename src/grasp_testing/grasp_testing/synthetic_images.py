"""Synthetic test images of uniformly coloured objects, with their true outlines.

For tests and benchmarks of the tracker: each ``draw_*`` function renders one object on a
neutral grey background and returns ``(rgb, outline)``, an (H, W, 3) uint8 RGB image and the
object's true outline as an (N, 2) float array of (x, y) points in the tracker's winding
(object on the left of the direction of travel, y down: see :mod:`grasp_common.polygons`).

Coordinates are the tracker's: pixel (x, y) is the square centred on the integer point (x, y),
so a boundary at x = 10.5 lies exactly between pixels 10 and 11. Edges are anti-aliased: every
pixel gets the share of its area that the object covers (estimated on a ``supersample`` ×
``supersample`` sub-pixel grid), so the edge lies where the outline says to a small fraction
of a pixel. Optional Gaussian noise is added per channel, deterministic for a given ``seed``.

How well a snake matches these outlines is :mod:`grasp_vision_snakes.algorithm.segmentation_scores`
(:func:`iou`, :func:`mean_boundary_distance`). Pure numpy and OpenCV, no ROS.
"""

from __future__ import annotations

import cv2
import numpy as np

from grasp_common.polygons import object_on_left, supersampled_mask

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


def rectangle_outline(x0: float, y0: float, x1: float, y1: float, count: int) -> np.ndarray:
    """``count`` points evenly along the rectangle [x0, x1] × [y0, y1] (a finger's outline at
    the tracker's spacing, where :func:`square_outline` gives the corners only)."""
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]], float)
    lengths = np.hypot(*np.diff(corners, axis=0).T)
    along = np.linspace(0.0, lengths.sum(), count, endpoint=False)
    points = np.column_stack([np.interp(along, np.r_[0, np.cumsum(lengths)], corners[:, k])
                              for k in (0, 1)])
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
    fine = supersampled_mask(outline - [x0, y0], (box_h * supersample, box_w * supersample),
                             supersample)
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
