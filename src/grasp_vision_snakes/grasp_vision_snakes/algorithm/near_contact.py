"""The sides of two outlines that nearly touch, moved onto edges fitted across their gap.

After :mod:`~grasp_vision_snakes.algorithm.subpixel` has put every outline on its edges one
by one, each point of one object's outline within ``NEAR_PX`` of another's is looked at
again along its image axis (the one its outward normal is closest to, as there): the pixels
from inside its object, across the gap, into the other, fitted whole by
:func:`~grasp_vision_snakes.algorithm.gap_fit.fit_gaps`, from the starts
:func:`~grasp_vision_snakes.algorithm.gap_fit.locate_gaps` gives where an outline was more
than a pixel off (a gap's shadow taken for the finger beside it). The point moves to the
fitted edge of its own object. The fit needs two things a narrow gap does not show;
:class:`GapMemory` keeps them from the frames where it was wide:

- the gap's colour, per pair of objects: the median, over the profiles where it is three
  pixels and more, of the pixel at its middle, followed with a decay (a cast shadow makes
  the gap darker than the surroundings elsewhere);
- the camera's blur σ: on those same wide profiles, the error of the best fit for each
  candidate σ, summed over frames with a decay; the smallest is the blur.

Until both are known for a pair its outlines stay as they are. The blur, a property of the
camera, is measured on the first ``BLUR_FRAMES`` frames that show a wide gap, then kept.
Once the fit finds a pair touching, it is not fitted again while their outlines, refined
one by one, are under ``STILL_TOUCHING_PX`` apart: the parts are held together (most of a
grasp), and there is no gap to measure.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from grasp_common.collision import outline_distance, point_to_segment_distances
from grasp_common.contact_pairs import pair_key
from grasp_common.polygons import bounding_box, boxes_apart, points_in_polygon
from grasp_vision_snakes.algorithm.gap_fit import (
    BLUR_CANDIDATES,
    MARGIN_PX,
    SEARCH_PX,
    GridSearch,
    blur_errors,
    blur_from_errors,
    fit_gaps,
    grid_best,
    locate_gaps,
)
from grasp_vision_snakes.algorithm.subpixel import outward_steps

#: Points this close (px) to another object's outline are refitted across the gap: wider
#: than the contact threshold by a few pixels, for the snakes that far off on a fingertip's
#: shaded rim (``gap_fit.locate_gaps`` finds the edges from there).
NEAR_PX = 6.0
#: Where a segment comes near another outline, it is sampled this often (px).
SAMPLE_PX = 1.0
#: At most this many points of an outline are refitted against another (the nearest).
MAX_PROFILES = 10
#: ... and only those less than this (px) further from it than the nearest: the rest
#: cannot set the outlines' distance.
BAND_PX = 2.0
#: Each point's shift is the median of its own and this many neighbours' either way.
MEDIAN_HALF_WIDTH = 1
#: A gap fitted this narrow (px) is touching.
TOUCH_PX = 0.05
#: A pair found touching is not refitted while its outlines, refined one by one, are less
#: than this apart (px): well under the contact threshold either way.
STILL_TOUCHING_PX = 0.5
#: Gaps this wide (px, as the outlines have them) show the gap's colour and the blur.
WIDE_PX = 3.0
#: How much of the gap's colour a frame keeps of the last.
GAP_COLOUR_MEMORY = 0.8
#: The blur is measured on gaps this wide (px) and more: on narrower ones it trades off
#: against the gap's width.
BLUR_WIDE_PX = 3.5
#: The blur (a property of the camera) is measured on this many frames, then kept.
BLUR_FRAMES = 30
#: How much of the blur's summed errors a frame keeps of the last.
BLUR_MEMORY = 0.9
#: Blur is measured on at most this many wide profiles a frame (its cost is one fit each
#: per candidate σ).
_BLUR_PROFILES = 4
#: Ray offsets along a point's axis, px: MARGIN_PX before it, the gap, MARGIN_PX past it.
_OFFSETS = np.arange(-MARGIN_PX, MARGIN_PX + int(np.ceil(NEAR_PX + SEARCH_PX)) + 1)


Distances = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class NearContactKernels:
    """The refit's two hot loops: the numpy references, or their compiled twins
    (:mod:`gap_kernel`, chosen by :func:`greedy_backend.near_contact_kernels_for`)."""

    distances: Distances  # (points, polygon) → each point's distance to the outline
    search: GridSearch = grid_best
    outline_distance: Callable[[np.ndarray, np.ndarray], float] = outline_distance


@dataclass
class GapMemory:
    """What narrow gaps do not show, from the frames where they were wide."""

    gap_colour: dict[frozenset[str], np.ndarray] = field(default_factory=dict)
    blur_errors: np.ndarray | None = None
    blur_frames: int = 0  # frames the blur was measured on
    # Pairs the fit found touching on the last frame: while their outlines (as refined one
    # by one) are still nearly touching, there is no gap to fit, and the fit is skipped.
    touching: set[frozenset[str]] = field(default_factory=set)

    @property
    def blur(self) -> float | None:
        """The camera's blur σ (px), once measured."""
        if self.blur_errors is None:
            return None
        return blur_from_errors(self.blur_errors)

    def add_blur_errors(self, errors: np.ndarray) -> None:
        self.blur_frames += 1
        self.blur_errors = errors if self.blur_errors is None else (
            BLUR_MEMORY * self.blur_errors + errors)


@dataclass(frozen=True)
class _Profiles:
    """The gap profiles of one frame: one per point near another object."""

    outline: np.ndarray  # (P,) index of the outline the point is on
    group: np.ndarray  # (P,) which (outline, other outline) the profile is of
    point: np.ndarray  # (P,) the point's index in it
    pair: list[frozenset[str]]  # the pair of objects (its pair_key), per profile
    step: np.ndarray  # (P, 2) the point's axis, outwards
    colours: np.ndarray  # (P, K, 3)
    start_a: np.ndarray  # (P,) the point, in profile pixels
    start_b: np.ndarray  # (P,) where the other outline crosses the axis


def _ray_crossing(points: np.ndarray, steps: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Per point, the smallest t ≥ −SEARCH_PX at which p + t·step crosses ``polygon``'s
    outline (inf where it does not)."""
    start = polygon
    edge = np.roll(polygon, -1, axis=0) - start  # (N, 2)
    offset = start[None] - points[:, None]  # (P, N, 2)
    denominator = steps[:, None, 0] * edge[None, :, 1] - steps[:, None, 1] * edge[None, :, 0]
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (offset[..., 0] * edge[None, :, 1] - offset[..., 1] * edge[None, :, 0]) / denominator
        s = (offset[..., 0] * steps[:, None, 1] - offset[..., 1] * steps[:, None, 0]) / denominator
    hit = (denominator != 0) & (s >= 0) & (s < 1) & (t >= -SEARCH_PX)
    return np.where(hit, t, np.inf).min(axis=1)


def _distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(M,) distance of each point to the closed ``polygon``'s outline."""
    return point_to_segment_distances(points, polygon).min(axis=1)


NUMPY_KERNELS = NearContactKernels(_distances, grid_best)


def _in_box(points: np.ndarray, box: tuple[float, float, float, float], margin: float
            ) -> np.ndarray:
    """Which points lie within ``margin`` of the box (x_min, y_min, x_max, y_max)."""
    return ((points[:, 0] >= box[0] - margin) & (points[:, 0] <= box[2] + margin)
            & (points[:, 1] >= box[1] - margin) & (points[:, 1] <= box[3] + margin))


def _with_samples_near(own: np.ndarray, other: np.ndarray, distances: Distances
                       ) -> np.ndarray:
    """``own`` with points added on its segments every ``SAMPLE_PX`` where they come within
    ``NEAR_PX`` of ``other``: a straight side has its points far apart, and the gap's
    narrowest place can be anywhere between them."""
    ends = np.roll(own, -1, axis=0)
    lengths = np.hypot(*(ends - own).T)
    # A segment comes within NEAR_PX of ``other`` only if an end is within that and half
    # its length (the ends tested only in the other's box).
    candidate = _in_box(own, bounding_box(other), NEAR_PX + lengths.max())
    if not candidate.any():
        return own
    near_end = np.zeros(len(own), dtype=bool)
    reach = NEAR_PX + lengths.max() / 2
    near_end[candidate] = distances(own[candidate], other) < reach
    split = (near_end | np.roll(near_end, -1)) & (lengths > SAMPLE_PX)
    if not split.any():
        return own
    pieces = np.where(split, np.ceil(lengths / SAMPLE_PX).astype(np.intp), 1)
    owner = np.repeat(np.arange(len(own)), pieces)
    first = np.cumsum(pieces) - pieces
    fraction = (np.arange(len(owner)) - np.repeat(first, pieces)) / np.repeat(pieces, pieces)
    samples = own[owner] + fraction[:, None] * (ends - own)[owner]
    added = np.flatnonzero(fraction > 0)
    keep = fraction == 0
    keep[added] = distances(samples[added], other) < NEAR_PX
    return samples[keep]


def _profiles(rgb: np.ndarray, outlines: list[np.ndarray], names: list[str],
              touching: set[frozenset[str]], kernels: NearContactKernels
              ) -> tuple[_Profiles | None, list[np.ndarray], set[frozenset[str]]]:
    """The gap profiles of the points near another outline (the ``MAX_PROFILES`` nearest
    of each outline to each other), the outlines with points added where they are near
    (:func:`_with_samples_near`), and the pairs left out: ``touching``, and their outlines
    still under ``STILL_TOUCHING_PX`` apart."""
    height, width = rgb.shape[:2]
    boxes = [bounding_box(o) for o in outlines]
    still = {(i, j) for i in range(len(outlines)) for j in range(i + 1, len(outlines))
             if pair_key(names[i], names[j]) in touching
             and kernels.outline_distance(outlines[i], outlines[j]) < STILL_TOUCHING_PX}
    close = [(i, j) for i in range(len(outlines)) for j in range(len(outlines))
             if i != j and not boxes_apart(boxes[i], boxes[j], NEAR_PX)
             and (min(i, j), max(i, j)) not in still]
    skipped = {pair_key(names[i], names[j]) for i, j in still}
    outlines = list(outlines)
    for i, j in close:
        outlines[i] = _with_samples_near(outlines[i], outlines[j], kernels.distances)
    found = []
    for i, j in close:
        own = outlines[i]
        # Signed: a point inside the other outline (the two overlap) is the nearest.
        distance = np.full(len(own), np.inf)
        candidate = np.flatnonzero(_in_box(own, boxes[j], NEAR_PX))
        if not len(candidate):
            continue
        distance[candidate] = kernels.distances(own[candidate], outlines[j])
        inside = points_in_polygon(own[candidate], outlines[j])
        distance[candidate[inside]] *= -1.0
        index = np.flatnonzero((distance < NEAR_PX) & (distance < distance.min() + BAND_PX))
        index = np.sort(index[np.argsort(distance[index], kind='stable')[:MAX_PROFILES]])
        if not len(index):
            continue
        ring = np.arange(len(own))
        steps = outward_steps(own, np.stack((ring - 1, ring + 1)) % len(own))[:, index].T
        t_other = _ray_crossing(own[index], steps, outlines[j])
        keep = t_other <= NEAR_PX
        if keep.any():
            found.append((i, j, index[keep], steps[keep], t_other[keep]))
    if not found:
        return None, outlines, skipped
    outline = np.concatenate([np.full(len(f[2]), f[0]) for f in found])
    group = np.concatenate([np.full(len(f[2]), k) for k, f in enumerate(found)])
    point = np.concatenate([f[2] for f in found])
    step = np.concatenate([f[3] for f in found])
    t_other = np.concatenate([f[4] for f in found])
    pair = [pair_key(names[i], names[j]) for i, j, index, _, _ in found for _ in index]
    points = np.stack([outlines[o][p] for o, p in zip(outline, point, strict=True)])
    base = np.rint(points)
    along = ((points - base) * step).sum(axis=1)  # the point's offset on its axis
    pixels = base[:, None] + _OFFSETS[None, :, None] * step[:, None]  # (P, K, 2)
    x = np.clip(pixels[..., 0], 0, width - 1).astype(np.intp)
    y = np.clip(pixels[..., 1], 0, height - 1).astype(np.intp)
    start_a = MARGIN_PX + along
    return _Profiles(outline, group, point, pair, step, rgb[y, x].astype(np.float64), start_a,
                     start_a + np.maximum(t_other, 0.0)), outlines, skipped


def _gap_colours(profiles: _Profiles) -> tuple[np.ndarray, np.ndarray]:
    """Which profiles are wide (P,), and on them the colour of the pixel at the middle of
    the gap (P, 3; NaN elsewhere): at least 1.5 px from both outlines, so background even
    where an outline is a pixel off."""
    wide = profiles.start_b - profiles.start_a >= WIDE_PX
    middle = np.rint(0.5 * (profiles.start_a + profiles.start_b)).astype(np.intp)
    colour = profiles.colours[np.arange(len(middle)), middle]
    return wide, np.where(wide[:, None], colour, np.nan)


def _median_of_neighbours(values: np.ndarray, group: np.ndarray,
                          half: int = MEDIAN_HALF_WIDTH) -> np.ndarray:
    """Each value the median of itself and its ``half`` neighbours either way in its group
    (consecutive points of one outline near one other; fewer where the group ends): one
    profile's noise, or a pixel of texture, would otherwise set the outlines' distance,
    which is a minimum over their points."""
    count = len(values)
    index = np.arange(count)[:, None] + np.arange(-half, half + 1)[None]  # (P, 2h + 1)
    inside = (index >= 0) & (index < count)
    index = np.clip(index, 0, count - 1)
    inside &= group[index] == group[:, None]
    window = np.where(inside, values[index], np.nan)
    return np.nanmedian(window, axis=1)


def refine_near_contact(rgb: np.ndarray, outlines: list[np.ndarray], names: list[str],
                        memory: GapMemory, kernels: NearContactKernels | None = None
                        ) -> list[np.ndarray]:
    """``outlines`` (each (N, 2), object on the left) with every point near another
    outline moved onto the edge fitted across the gap; ``memory`` is updated and used.
    ``kernels``: the numpy references by default (:data:`NUMPY_KERNELS`)."""
    kernels = kernels or NUMPY_KERNELS
    profiles, outlines, memory.touching = _profiles(rgb, outlines, names, memory.touching,
                                                    kernels)
    if profiles is None:
        return outlines
    wide, colour = _gap_colours(profiles)
    for key in set(profiles.pair):
        chosen = wide & np.array([p == key for p in profiles.pair])
        if chosen.any():
            seen = np.median(colour[chosen], axis=0)
            last = memory.gap_colour.get(key)
            memory.gap_colour[key] = seen if last is None else (
                GAP_COLOUR_MEMORY * last + (1.0 - GAP_COLOUR_MEMORY) * seen)
    clear = wide & (profiles.start_b - profiles.start_a >= BLUR_WIDE_PX)
    if clear.any() and memory.blur_frames < BLUR_FRAMES:
        sample = np.flatnonzero(clear)[:_BLUR_PROFILES]
        memory.add_blur_errors(blur_errors(
            profiles.colours[sample], profiles.start_a[sample], profiles.start_b[sample],
            colour[sample], BLUR_CANDIDATES, kernels.search))
    sigma = memory.blur
    known = np.array([p in memory.gap_colour for p in profiles.pair])
    if sigma is None or not known.any():
        return outlines
    chosen = np.flatnonzero(known)
    gap = np.stack([memory.gap_colour[profiles.pair[k]] for k in chosen])
    colours = profiles.colours[chosen]
    start_a, start_b = locate_gaps(colours, profiles.start_a[chosen],
                                   profiles.start_b[chosen], gap, sigma, kernels.search)
    a, b, _ = fit_gaps(colours, start_a, start_b, gap, sigma, kernels.search)
    memory.touching |= {profiles.pair[k] for k in chosen[b - a < TOUCH_PX]}
    moved = [o.copy() for o in outlines]
    shift = _median_of_neighbours(a - profiles.start_a[chosen], profiles.group[chosen])
    for k, delta in zip(chosen, shift, strict=True):
        moved[profiles.outline[k]][profiles.point[k]] += delta * profiles.step[k]
    return moved
