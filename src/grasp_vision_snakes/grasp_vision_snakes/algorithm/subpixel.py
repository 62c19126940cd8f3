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

The four pixels are taken around the steepest colour step from the mask's change to two
pixels past it (:func:`_steepest_step`): under shading (a round part's rim away from the
light, a cast shadow) the object's colour darkens before its edge, and the mask ends a pixel
or two early. Reading the colours from the image around each point makes it work under
shading. Where the contrast is too low, or the colour does not change near the point, the
point stays.
"""

from __future__ import annotations

from itertools import accumulate

import numpy as np

#: Pixels sampled on each side of a point along its axis.
PROFILE_HALF_LENGTH = 4
_T = np.arange(-PROFILE_HALF_LENGTH, PROFILE_HALF_LENGTH + 1)  # profile offsets, px
#: The edge search looks at profile pixels 2 … 2·half − 2 only (it needs two pixels inside
#: the last object pixel and three beyond it): their object bits, as a number, index
#: _LAST_OBJECT.
_SEARCHED = slice(2, 2 * PROFILE_HALF_LENGTH - 1)
_BITS = 1 << np.arange(_SEARCHED.stop - _SEARCHED.start)
#: Profile pixels j − 2 … j + 3 around j, the last object pixel: O, the four that hold
#: the edge, and N (the first sure to be past it).
_AROUND = np.arange(-2, 4)
#: Where the edge search starts for each j: the inner side of pixel j − 1.
_EDGE_START = _T[np.arange(len(_T)) - 1] - 0.5
_X_AXIS = np.array([True, False])  # along x == this: which of (x, y) a profile runs along
_PREVIOUS_NEXT = np.array([[-1], [1]])


def _last_object_pixel_table() -> np.ndarray:
    """j for each pattern of object bits of the searched pixels, by its definition: the
    last object pixel before a non-object one (with two pixels inside it and three beyond
    it in the profile), the one nearest the point, the inner one on a tie; 0 if none."""
    patterns = np.arange(1 << len(_BITS))
    is_object = np.zeros((len(patterns), len(_T)), bool)
    is_object[:, _SEARCHED] = (patterns[:, None] & _BITS) > 0
    change = is_object[:, :-1] & ~is_object[:, 1:]  # pixel k object, k + 1 not
    change[:, :2] = False
    change[:, -2:] = False
    return np.argmin(np.where(change, np.abs(_T[:-1] + 0.5)[None], np.inf), axis=1)


_LAST_OBJECT = _last_object_pixel_table()


def _surround(differences: np.ndarray, beyond: np.ndarray, bounds: list[tuple[int, int]],
              min_contrast: float) -> np.ndarray:
    """Each snake's surroundings colour (3, S): the median, over its points whose outside
    is uniform (the pixels two and three past the edge alike: ``differences`` (3, P)
    between them), of ``beyond``, the colour three pixels past the edge (3, P).
    ``bounds``: each snake's points, [start, end)."""
    uniform = np.abs(differences).sum(axis=0) < min_contrast
    medians = np.empty((3, len(bounds)))
    for index, (start, end) in enumerate(bounds):
        chosen = uniform[start:end]
        own = beyond[:, start:end]
        medians[:, index] = _median(own[:, chosen] if chosen.any() else own)
    return medians


def _median(values: np.ndarray) -> np.ndarray:
    """np.median(values, axis=1) of a few columns, without its wrapper's cost (the same
    values: the middle column of the sorted rows, or the mean of the middle two)."""
    ordered = np.sort(values, axis=1)
    middle = ordered.shape[1] // 2
    if ordered.shape[1] % 2:
        return ordered[:, middle]
    return (ordered[:, middle - 1] + ordered[:, middle]) / 2.0


def _object_shares(differences: np.ndarray, found: np.ndarray,
                   min_contrast: float) -> tuple[np.ndarray, np.ndarray]:
    """Object share of the four edge pixels of each point (4, P), and whether it could be
    told (only where ``found``, an edge in the profile).

    ``differences`` (3, 6, P): the colours of profile pixels j − 2 … j + 3 less N, that of
    pixel j + 3 (the first sure to be past the edge); the first, O − N, is the object's (two
    pixels inside the edge); the last (N − N, nothing) holds G − N instead, G the
    surroundings' colour. Two colours (O, N) where N is the surroundings; three where N is
    another object, close enough that the gap between them (of colour G) is one or two
    pixels: each pixel is unmixed into its shares of the three by least squares, the shares
    summing to one.
    """
    # Every dot product at once, over the channels: (O − N, I − N …, G − N)·(O − N) and
    # ·(G − N), (2, 6, P). The colours are whole levels and G a median of them (a half level
    # at most), so each is exact in float64, whatever order it is summed in.
    ends = differences[:, ::5, None]  # O − N, G − N (3, 2, 1, P)
    dots = (differences[:, None] * ends).sum(axis=0)
    aa, ab = dots[0, 0], dots[0, 1:5]  # (O − N)², (I − N)·(O − N)
    ag, gb, gg = dots[1, 0], dots[1, 1:5], dots[1, 5]  # ·(G − N)
    floor = min_contrast ** 2
    usable = aa >= floor
    share = ab / np.where(usable, aa, 1.0)
    # Normal equations of I − N = a·(O − N) + g·(G − N), per point; only where the three
    # colours are distinct and not on one line.
    neighbour = found & (gg >= floor)
    if neighbour.any():  # a colour past the edge unlike the surroundings': most frames, none
        determinant = aa * gg - ag * ag
        neighbour &= determinant > 0.05 * aa * gg
        three = (gg * ab - ag * gb) / np.where(neighbour, determinant, 1.0)
        share = np.where(neighbour, three, share)
    return np.minimum(np.maximum(share, 0.0), 1.0), usable & found  # np.clip, no wrapper


def outward_steps(points: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
    """Each point's profile direction (2, P): (±1, 0) or (0, ±1), the image axis its
    outward normal is closest to, x on a tie; (1, 0) where it has none (it will not move).
    ``neighbours`` (2, P): the indices of each point's previous and next point.

    The normal is −:func:`~grasp_vision_snakes.algorithm.energies.inward_normals`, computed here the
    same way, operation for operation (so to the bit), with x and y as rows of the points:
    numpy's inner loops then run over the points, not over pairs of coordinates.
    """
    xy = points.T
    ring = xy[:, neighbours]  # (2, 2, P): x, y of p_{i−1}, p_{i+1}
    to_neighbours = ring - xy[:, None]
    distances = np.hypot(to_neighbours[0], to_neighbours[1])
    if (distances > 0).all():
        unit = to_neighbours / distances
        bisector = unit[:, 0] + unit[:, 1]
    else:  # a neighbour on top of the point: 0/0, no direction (then the chord's normal)
        with np.errstate(divide='ignore', invalid='ignore'):
            unit = to_neighbours / distances
            bisector = unit[:, 0] + unit[:, 1]
        np.copyto(bisector, 0.0, where=np.isnan(bisector))
    chord = ring[:, 1] - ring[:, 0]  # its left, (dy, −dx), is the object's side
    length = np.hypot(bisector[0], bisector[1])
    straight = length < 1e-9
    if straight.any():
        bisector = np.where(straight, np.stack((chord[1], -chord[0])), bisector)
        length = np.hypot(bisector[0], bisector[1])
    side = bisector[0] * chord[1]
    side -= bisector[1] * chord[0]  # the dot product with the left, (dy, −dx)
    np.negative(bisector, out=bisector, where=side < 0)  # |bisector| stays: length holds
    if (length > 0).all():
        normal = bisector / length
    else:
        with np.errstate(divide='ignore', invalid='ignore'):
            normal = bisector / length
        np.copyto(normal, 0.0, where=~(length > 0))
    size = np.abs(normal)
    away = np.where(normal > 0, -1.0, 1.0)  # sign of the outward normal; +1 where it is 0
    return np.where((size[0] >= size[1]) == _X_AXIS[:, None], away, 0.0)


#: The steepest step is looked for from the mask's change to this many pixels past it.
STEEP_SEARCH_PX = 2
_J_HIGH = len(_T) - 4  # the last j the edge's pixels fit around (three past it)
_STEP_CANDIDATES = np.arange(0, STEEP_SEARCH_PX + 1)[:, None]


def _steepest_step(rgb: np.ndarray, profile: np.ndarray, width: int, j: np.ndarray,
                   found: np.ndarray) -> np.ndarray:
    """j moved onto the pixel before the steepest step away from the object's colour (that
    of pixel j − 2, as the unmixing takes it), from the mask's change up to
    ``STEEP_SEARCH_PX`` past it; the innermost on a tie, so j itself when it is as steep.

    The mask says where the colour turns *unlike the object*; on a round part's rim away
    from the light, or where a shadow falls, the object's own colour darkens first and the
    mask ends a pixel or two before the outline. The outline is where the colour changes
    fastest: the pixels' integration and the lens spread an edge over a pixel or two,
    shading over many. On exact-coverage edges the two agree (the step beside the mask's
    change is the edge's own).
    """
    if not found.any():
        return j
    count = j.shape[0]
    points = np.arange(count)
    flat = profile[1] * width + profile[0]  # (T, P)
    colours = np.take(rgb.reshape(-1, 3), flat, axis=0).astype(np.int32)  # (T, P, 3)
    reference = colours[np.maximum(j - 2, 0), points]  # O (P, 3)
    away = np.abs(colours - reference[None]).sum(axis=2)  # (T, P), L1 from O
    steps = away[1:] - away[:-1]  # step k: from pixel k to pixel k + 1
    candidates = j[None] + _STEP_CANDIDATES  # (C, P)
    valid = candidates <= _J_HIGH
    strength = np.where(valid, steps[np.minimum(candidates, _J_HIGH), points],
                        np.iinfo(np.int32).min)
    best = candidates[np.argmax(strength, axis=0), points]
    return np.where(found, best, j)


def _padded_masks(masks: list[np.ndarray], origins: list[tuple[int, int]]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The masks, each with a border of one 0 pixel, in one flat buffer; and per mask (as
    columns) its origin x, y, width, height, the buffer index of its pixel (0, 0), and its
    padded width (the index of pixel (mx, my) is that + my·padded width + mx, for mx in
    −1 … width and my in −1 … height: a pixel outside, clamped to those, is not object)."""
    shapes = [(h + 2, w + 2) for h, w in (mask.shape for mask in masks)]
    flat = np.zeros(sum(h * w for h, w in shapes), np.uint8)
    table = np.empty((6, len(masks)), np.intp)
    offset = 0
    for index, (mask, (x0, y0), (h, w)) in enumerate(zip(masks, origins, shapes, strict=True)):
        flat[offset:offset + h * w].reshape(h, w)[1:-1, 1:-1] = mask
        table[:, index] = x0, y0, w - 2, h - 2, offset + w + 1, w
        offset += h * w
    return flat, table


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
    chosen = [i for i, points in enumerate(snakes) if len(points) >= 3]
    refined = [points if i in chosen else points.copy() for i, points in enumerate(snakes)]
    if not chosen:
        return refined
    counts = [len(snakes[i]) for i in chosen]
    ends = list(accumulate(counts))
    bounds = [(end - n, end) for end, n in zip(ends, counts, strict=True)]
    points = snakes[chosen[0]] if len(chosen) == 1 else np.concatenate([snakes[i] for i in chosen])
    count = ends[-1]
    height, width = rgb.shape[:2]
    # Previous and next point of each point (2, P), within its own snake.
    neighbours = np.arange(count) + _PREVIOUS_NEXT
    for start, end in bounds:
        neighbours[0, start], neighbours[1, end - 1] = end - 1, start
    step = outward_steps(points, neighbours)

    # The arrays below have the points last (…, P): numpy's inner loops then run over the
    # points, not over 2 coordinates or 3 channels, several times cheaper at these sizes.
    # Profile pixel k of each point: (x, y) = base + t[k]·step, clamped to the image
    # (2, T, P; whole numbers, so in integers).
    base = np.rint(points)
    profile = base.T.astype(np.intp, order='C')[:, None] + (
        step.astype(np.intp)[:, None] * _T[:, None])
    profile = np.minimum(np.maximum(profile, 0), np.array([width - 1, height - 1])[:, None, None])
    # The searched pixels' object bits (5, P). The masks, each with a border of 0, in one
    # buffer: a pixel outside its snake's region, clamped into that border, is not object.
    flat, table = _padded_masks([masks[i] for i in chosen], [mask_origins[i] for i in chosen])
    snake = np.repeat(np.arange(len(chosen)), counts) if len(chosen) > 1 else slice(None)
    table = table[:, snake]  # each point's (one snake: the column of all)
    inner = np.minimum(np.maximum(profile[:, _SEARCHED] - table[0:2, None], -1),
                       table[2:4, None])  # (mx, my), −1 … size
    is_object = np.take(flat, table[4] + inner[1] * table[5] + inner[0]) > 0

    # j: the last object pixel before a non-object one, the one nearest the point (a table
    # of the searched pixels' object bits); 0, no edge found.
    j = np.take(_LAST_OBJECT, _BITS @ is_object)
    found = j > 0
    # Moved on to the steepest step past it (shading darkens the object before its edge).
    j = _steepest_step(rgb, profile, width, j, found)
    # The colours of pixels j − 2 … j + 3 (3, 6, P). Where no edge was found (j = 0), j − 2
    # and j − 1 wrap round to the profile's end; of those points only pixels j + 2 and
    # j + 3 are used, by _surround.
    pixels = (profile[1] * width + profile[0])[j + _AROUND[:, None], np.arange(count)]
    colours = np.take(rgb.reshape(-1, 3), pixels, axis=0).transpose(2, 0, 1).astype(
        np.float64, order='C')
    beyond = colours[:, 5]  # N
    differences = colours - beyond[:, None]
    medians = _surround(differences[:, 4], beyond, bounds, min_contrast)
    # Row 5, N − N, is nothing: it takes G − N.
    differences[:, 5] = medians[:, snake] - beyond
    share, usable = _object_shares(differences, found, min_contrast)
    # Pixels j−1 … j+2 hold the edge: it lies their total object share past j−1's inner side.
    edge = np.take(_EDGE_START, j) + share.sum(axis=0)
    moved = np.where(usable[:, None], base + edge[:, None] * step.T, points)
    for i, (start, end) in zip(chosen, bounds, strict=True):
        refined[i] = moved[start:end]
    return refined
