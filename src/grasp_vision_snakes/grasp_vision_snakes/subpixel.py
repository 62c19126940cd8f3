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


def _surround(colours: np.ndarray, j: np.ndarray, snake: np.ndarray, snakes: int,
              min_contrast: float) -> np.ndarray:
    """Each point's surroundings colour (P, 3): the median, over its snake's points whose
    outside is uniform, of the colour three pixels past the edge."""
    rows = np.arange(len(j))
    first, second = colours[rows, j + 2], colours[rows, j + 3]
    uniform = np.abs(first - second).sum(axis=1) < min_contrast
    medians = np.empty((snakes, 3))
    for index in range(snakes):
        own = snake == index
        chosen = own & uniform
        medians[index] = _median(second[chosen if chosen.any() else own])
    return medians[snake]


def _median(values: np.ndarray) -> np.ndarray:
    """np.median(values, axis=0) of a few rows, without its wrapper's cost (the same
    values: the middle row of the sorted columns, or the mean of the middle two)."""
    ordered = np.sort(values, axis=0)
    middle = len(ordered) // 2
    if len(ordered) % 2:
        return ordered[middle]
    return (ordered[middle - 1] + ordered[middle]) / 2.0


def _object_shares(window: np.ndarray, inside: np.ndarray, beyond: np.ndarray,
                   surround: np.ndarray, min_contrast: float) -> tuple[np.ndarray, np.ndarray]:
    """Object share of each pixel of ``window`` (P, K, 3), and whether it could be told.

    Two colours (object ``inside``, ``beyond`` it) where beyond is the surroundings; three
    where ``beyond`` is another object, close enough that the gap between them (of the
    ``surround`` colour) is one or two pixels: each pixel is unmixed into its shares of the
    three by least squares, the shares summing to one.
    """
    contrast = inside - beyond  # (P, 3) O − N
    gap = surround - beyond  # (P, 3) G − N
    offsets = window - beyond[:, None, :]  # (P, K, 3) I − N
    aa = np.einsum('pc,pc->p', contrast, contrast)
    gg = np.einsum('pc,pc->p', gap, gap)
    ag = np.einsum('pc,pc->p', contrast, gap)
    ab = np.einsum('pkc,pc->pk', offsets, contrast)
    gb = np.einsum('pkc,pc->pk', offsets, gap)
    floor = min_contrast ** 2
    usable = aa >= floor
    two = ab / np.where(usable, aa, 1.0)[:, None]
    # Normal equations of I − N = a·(O − N) + g·(G − N), per point; only where the three
    # colours are distinct and not on one line.
    determinant = aa * gg - ag * ag
    neighbour = (gg >= floor) & (determinant > 0.05 * aa * gg)
    three = (gg[:, None] * ab - ag[:, None] * gb) / np.where(neighbour, determinant, 1.0)[:, None]
    share = np.where(neighbour[:, None], three, two)
    return np.minimum(np.maximum(share, 0.0), 1.0), usable  # np.clip, without its wrapper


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
    return refine_outlines(rgb, [points], [mask], [mask_origin], min_contrast)[0]


def refine_outlines(
    rgb: np.ndarray,
    snakes: list[np.ndarray],
    masks: list[np.ndarray],
    mask_origins: list[tuple[int, int]],
    min_contrast: float = 24.0,
) -> list[np.ndarray]:
    """:func:`refine_outline` for several snakes at once (one mask and origin each).

    One pass over all their points: numpy's per-call overhead, not arithmetic, is the cost
    at these sizes, so three snakes cost about what one does.
    """
    snakes = [np.asarray(points, dtype=np.float64) for points in snakes]
    refined = [points.copy() for points in snakes]
    chosen = [i for i, points in enumerate(snakes) if len(points) >= 3]
    if not chosen:
        return refined
    counts = np.array([len(snakes[i]) for i in chosen])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    snake = np.repeat(np.arange(len(chosen)), counts)
    local = np.arange(counts.sum()) - starts[snake]
    points = np.concatenate([snakes[i] for i in chosen])
    previous = points[starts[snake] + (local - 1) % counts[snake]]
    following = points[starts[snake] + (local + 1) % counts[snake]]
    count = len(points)
    height, width = rgb.shape[:2]

    outward = -inward_normals(points, previous, following)
    along_x = np.abs(outward[:, 0]) >= np.abs(outward[:, 1])
    step = np.zeros((count, 2))
    step[along_x, 0] = np.sign(outward[along_x, 0])
    step[~along_x, 1] = np.sign(outward[~along_x, 1])
    step[~step.any(axis=1), 0] = 1.0  # a point with no normal: any axis, it will not move

    half = PROFILE_HALF_LENGTH
    t = np.arange(-half, half + 1)
    base = np.rint(points)
    pixels = base[:, None, :] + t[None, :, None] * step[:, None, :]
    x = np.minimum(np.maximum(pixels[..., 0].astype(np.intp), 0), width - 1)
    y = np.minimum(np.maximum(pixels[..., 1].astype(np.intp), 0), height - 1)
    colours = rgb[y, x].astype(np.float64)  # (P, T, 3)
    # Every mask in one flat buffer: pixel (mx, my) of snake s at offset[s] + my·w[s] + mx.
    flat = np.concatenate([masks[i].ravel() for i in chosen] + [np.zeros(1, np.uint8)])
    shapes = np.array([masks[i].shape for i in chosen], dtype=np.intp).reshape(-1, 2)
    offsets = np.concatenate([[0], np.cumsum(shapes[:, 0] * shapes[:, 1])[:-1]])
    origins = np.array([mask_origins[i] for i in chosen], dtype=np.intp).reshape(-1, 2)
    mx = x - origins[snake, 0][:, None]
    my = y - origins[snake, 1][:, None]
    mask_w, mask_h = shapes[snake, 1][:, None], shapes[snake, 0][:, None]
    in_mask = (mx >= 0) & (my >= 0) & (mx < mask_w) & (my < mask_h)
    index = np.where(in_mask, offsets[snake][:, None] + my * mask_w + mx, len(flat) - 1)
    is_object = flat[index] > 0

    # j: the last object pixel before a non-object one, the one nearest the point; it
    # needs two pixels inside it and three beyond it in the profile.
    change = is_object[:, :-1] & ~is_object[:, 1:]  # (P, T-1): pixel k object, k+1 not
    change[:, :2] = False
    change[:, -2:] = False
    found = change.any(axis=1)
    j = np.argmin(np.where(change, np.abs(t[:-1] + 0.5)[None], np.inf), axis=1)  # into t
    rows = np.arange(count)
    inside = colours[rows, j - 2]  # O: two pixels in from the last object pixel
    beyond = colours[rows, j + 3]  # the first pixel sure to be past the edge
    window = colours[rows[:, None], j[:, None] + np.arange(-1, 3)[None]]  # (P, 4, 3)
    surround = _surround(colours, j, snake, len(chosen), min_contrast)
    share, usable = _object_shares(window, inside, beyond, surround, min_contrast)
    usable &= found
    # Pixels j−1 … j+2 hold the edge: it lies their total object share past j−1's inner side.
    edge = t[j - 1] - 0.5 + share.sum(axis=1)
    moved = np.where(usable[:, None], base + edge[:, None] * step, points)
    for k, i in enumerate(chosen):
        refined[i] = moved[starts[k]:starts[k] + counts[k]]
    return refined
