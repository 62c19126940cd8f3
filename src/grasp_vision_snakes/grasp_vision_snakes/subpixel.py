"""Sub-pixel outline of a converged snake: where each point's edge really crosses its pixel.

The greedy iteration moves points by whole pixels, so a converged snake sits on the pixels of
the boundary, up to half a pixel or more from the true outline, and the distance between two
snakes is quantised in pixels. Contact is a question about a fraction of a pixel (the paper's
threshold is 1 px, and fingers close by a tenth of a pixel a frame), so the outline the
tracker *publishes* is refined; the snake it keeps tracking with stays on whole pixels.

The model is the one of every camera sensor: a pixel the edge crosses sees the mix of the
colours on either side, each by the share of its area it covers. Along the axis (x or y) the
edge's normal is closest to, pointing away from the object, the profile of pixels runs:
object, the edge's pixel(s), outside; the edge lies the profile's total object share past the
last pure object pixel. The object's colour mask says where the colour changes (to a pixel
either way); the four pixels around that change are unmixed into their shares of

* two colours, the object's ``O`` (two pixels inside the change) and what is beyond it
  (``N``, three pixels past it): the projection of ``I − N`` onto ``O − N``; or
* three, where ``N`` is another object and not the snake's surroundings ``G`` (the median
  colour past the edge along the rest of the snake): a finger a pixel from a bolt, with a
  strip of background between them. Each pixel is then ``a·O + g·G + n·N``, ``a + g + n = 1``,
  solved by least squares over the three channels.

Reading the colours from the image around each point makes it work under shading. Where the
contrast is too low, or the colour does not change near the point, the point stays.
"""

from __future__ import annotations

import numpy as np

from grasp_vision_snakes.energies import inward_normals

#: Pixels sampled on each side of a point along its axis.
PROFILE_HALF_LENGTH = 4


def _surround(colours: np.ndarray, j: np.ndarray, min_contrast: float) -> np.ndarray:
    """The snake's surroundings colour: median of the profiles whose outside is uniform."""
    rows = np.arange(len(j))
    first, second = colours[rows, j + 2], colours[rows, j + 3]
    uniform = np.abs(first - second).sum(axis=1) < min_contrast
    if not uniform.any():
        return np.median(second, axis=0)
    return np.median(second[uniform], axis=0)


def _object_shares(window: np.ndarray, inside: np.ndarray, beyond: np.ndarray,
                   surround: np.ndarray, min_contrast: float) -> tuple[np.ndarray, np.ndarray]:
    """Object share of each pixel of ``window`` (P, K, 3), and whether it could be told.

    Two colours (object ``inside``, ``beyond`` it) where beyond is the surroundings; three
    where ``beyond`` is another object, close enough that the gap between them (of the
    ``surround`` colour) is one or two pixels: each pixel is unmixed into its shares of the
    three by least squares, the shares summing to one.
    """
    contrast = inside - beyond  # (P, 3)
    contrast2 = np.einsum('pc,pc->p', contrast, contrast)
    usable = contrast2 >= min_contrast ** 2
    offsets = window - beyond[:, None, :]
    two = np.einsum('pkc,pc->pk', offsets, contrast) / np.where(usable, contrast2, 1.0)[:, None]
    gap = surround[None, :] - beyond  # (P, 3)
    neighbour = np.einsum('pc,pc->p', gap, gap) >= min_contrast ** 2
    # Normal equations of I − N = a·(O − N) + g·(G − N), per point.
    aa, gg = contrast2, np.einsum('pc,pc->p', gap, gap)
    ag = np.einsum('pc,pc->p', contrast, gap)
    determinant = aa * gg - ag * ag
    neighbour &= determinant > 0.05 * aa * gg  # the three colours are not on one line
    safe = np.where(neighbour, determinant, 1.0)
    ab = np.einsum('pkc,pc->pk', offsets, contrast)
    gb = np.einsum('pkc,pc->pk', offsets, gap)
    three = (gg[:, None] * ab - ag[:, None] * gb) / safe[:, None]
    share = np.where(neighbour[:, None], three, two)
    return np.clip(share, 0.0, 1.0), usable


def refine_outline(
    rgb: np.ndarray,
    points: np.ndarray,
    mask: np.ndarray,
    mask_origin: tuple[int, int],
    min_contrast: float = 24.0,
) -> np.ndarray:
    """Points of the closed snake ``points`` (P, 2; object on the left) moved onto the edge.

    ``rgb`` is the (H, W, 3) frame, ``mask`` the object's colour mask (nonzero = object) of
    the region whose top-left pixel is ``mask_origin`` (x, y). Each point moves along its
    axis by at most ``PROFILE_HALF_LENGTH − 1`` px; points with no usable edge stay.
    ``min_contrast`` is the smallest colour difference |O − X| (RGB levels) trusted.
    """
    points = np.asarray(points, dtype=np.float64)
    count = len(points)
    if count < 3:
        return points.copy()
    height, width = rgb.shape[:2]
    outward = -inward_normals(points, np.roll(points, 1, axis=0), np.roll(points, -1, axis=0))
    along_x = np.abs(outward[:, 0]) >= np.abs(outward[:, 1])
    step = np.zeros((count, 2))
    step[along_x, 0] = np.sign(outward[along_x, 0])
    step[~along_x, 1] = np.sign(outward[~along_x, 1])
    step[~step.any(axis=1), 0] = 1.0  # a point with no normal: any axis, it will not move

    half = PROFILE_HALF_LENGTH
    t = np.arange(-half, half + 1)
    base = np.rint(points)
    pixels = base[:, None, :] + t[None, :, None] * step[:, None, :]
    x = np.clip(pixels[..., 0].astype(np.intp), 0, width - 1)
    y = np.clip(pixels[..., 1].astype(np.intp), 0, height - 1)
    colours = rgb[y, x].astype(np.float64)  # (P, T, 3)
    mx, my = x - mask_origin[0], y - mask_origin[1]
    in_mask = (mx >= 0) & (my >= 0) & (mx < mask.shape[1]) & (my < mask.shape[0])
    is_object = np.zeros(x.shape, dtype=bool)
    is_object[in_mask] = mask[my[in_mask], mx[in_mask]] > 0

    # j: the last object pixel before a non-object one, the one nearest the point; it
    # needs two pixels inside it and two beyond it in the profile.
    change = is_object[:, :-1] & ~is_object[:, 1:]  # (P, T-1): pixel k object, k+1 not
    allowed = np.zeros(change.shape[1], dtype=bool)
    allowed[2:-2] = True
    change &= allowed[None]
    found = change.any(axis=1)
    distance = np.where(change, np.abs(t[:-1] + 0.5)[None], np.inf)
    j = np.argmin(distance, axis=1)  # index into t
    rows = np.arange(count)
    inside = colours[rows, j - 2]  # O: two pixels in from the last object pixel
    beyond = colours[rows, j + 3]  # the first pixel sure to be past the edge
    window = colours[rows[:, None], j[:, None] + np.arange(-1, 3)[None]]  # (P, 4, 3)
    surround = _surround(colours, j, min_contrast)
    share, usable = _object_shares(window, inside, beyond, surround, min_contrast)
    usable &= found
    # Pixels j−1 … j+2 hold the edge: it lies their total object share past j−1's inner side.
    edge = t[j - 1] - 0.5 + share.sum(axis=1)
    return np.where(usable[:, None], base + edge[:, None] * step, points)
