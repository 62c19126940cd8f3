"""The per-frame clean-up and sub-pixel outline compute exactly what their plain versions do.

``subpixel.refine_outlines``, ``geometry.split_curved_segments``, ``remove_folds``,
``resample`` and the tracker's judgement are written for few numpy calls (lookup tables,
points as the last axis, one unsigned comparison for two bounds, padded masks instead of a
bounds test, fast paths when there is nothing to remove or split). Here each is checked, to
the bit, against the plain version it replaced, on scenes that reach every branch: points
on and past the image border and their mask's region, coincident and collinear points,
snakes of fewer than three points, two objects a pixel or two apart (three colours).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from grasp_common.polygons import (
    centroid,
    following,
    object_on_left,
    preceding,
    segments_intersect,
    vector_length,
)
from grasp_testing.synthetic_images import coverage, disc_outline, ellipse_outline
from grasp_vision_snakes.algorithm.energies import inward_normals
from grasp_vision_snakes.algorithm.geometry import (
    _split_segments,
    remove_folds,
    resample,
    segment_lengths,
    split_curved_segments,
    turn_cosine,
)
from grasp_vision_snakes.algorithm.subpixel import (
    _LAST_OBJECT,
    _SEARCHED,
    PROFILE_HALF_LENGTH,
    outward_steps,
    refine_outlines,
)
from grasp_vision_snakes.algorithm.tracker import (
    ObjectSpec,
    SnakeTracker,
    TrackerParameters,
    _border_fraction,
)

# --- the plain versions -----------------------------------------------------------------


def plain_turn_cosine(incoming, outgoing):
    norms = vector_length(incoming) * vector_length(outgoing)
    dot = incoming[..., 0] * outgoing[..., 0] + incoming[..., 1] * outgoing[..., 1]
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(norms > 0, dot / norms, -1.0)


def plain_split_segments(points, pieces):
    if np.all(pieces == 1):
        return points
    nxt = np.roll(points, -1, axis=0)
    owner = np.repeat(np.arange(len(points)), pieces)
    fraction = (np.arange(pieces.sum()) - np.repeat(np.cumsum(pieces) - pieces, pieces))
    fraction = fraction / pieces[owner]
    return points[owner] + fraction[:, None] * (nxt[owner] - points[owner])


def plain_split_curved_segments(points, max_sagitta, noise_turn=0.25):
    if len(points) < 5:
        return points
    back = points - np.roll(points, 2, axis=0)
    ahead = np.roll(points, -2, axis=0) - points
    turn = np.arccos(np.clip(plain_turn_cosine(back, ahead), -1.0, 1.0))
    turn[turn < noise_turn] = 0.0
    span = 0.5 * (vector_length(back) + vector_length(ahead))
    curvature = np.where(span > 0, turn / np.where(span > 0, span, 1.0), 0.0)
    curvature = np.maximum(curvature, np.roll(curvature, -1))
    lengths = segment_lengths(points)
    pieces = np.ceil(lengths * np.sqrt(curvature / (8.0 * max_sagitta)) - 1e-9).astype(int)
    return plain_split_segments(points, np.maximum(pieces, 1))


def plain_remove_folds(points, max_turn_degrees):
    cosines = plain_turn_cosine(points - np.roll(points, 1, axis=0),
                                np.roll(points, -1, axis=0) - points)
    spikes = cosines < np.cos(np.radians(max_turn_degrees))
    spikes &= ~np.roll(spikes, 1)
    if not spikes.any() or len(points) - spikes.sum() < 3:
        return points
    return points[~spikes]


def plain_chord_crosses(points, before, after):
    n = len(points)
    hits = segments_intersect(points[before][None], points[after][None], points,
                              np.roll(points, -1, axis=0))
    index = np.arange(n)
    touching = np.isin(index, [before, after]) | np.isin((index + 1) % n, [before, after])
    return bool((hits & ~touching).any())


def plain_remove_short_segments(points, min_length):
    points = np.asarray(points, dtype=np.float64)
    kept = set()
    while len(points) > 3:
        lengths = segment_lengths(points)
        if not (lengths < min_length).any():
            break
        order = np.argsort(lengths)
        shortest = next((int(i) for i in order if lengths[i] < min_length
                         and tuple(points[i]) + tuple(points[(i + 1) % len(points)]) not in kept),
                        None)
        if shortest is None:
            break
        n = len(points)
        a, b = shortest, (shortest + 1) % n
        options = sorted([(a, (a - 1) % n, b), (b, a, (b + 1) % n)],
                         key=lambda option: vector_length(points[option[2]] - points[option[1]]))
        for victim, before, after in options:
            if not plain_chord_crosses(points, before, after):
                points = np.delete(points, victim, axis=0)
                break
        else:
            kept.add(tuple(points[a]) + tuple(points[b]))
    return points


def plain_resample(points, min_length, max_length):
    points = plain_remove_short_segments(points, min_length)
    lengths = segment_lengths(points)
    return plain_split_segments(points, np.maximum(np.ceil(lengths / max_length).astype(int), 1))


def plain_centroid(points):
    x, y = points[:, 0], points[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2.0
    if abs(area) < 1e-9:
        return points.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)


def plain_steps(points, prev, nxt):
    """Each point's profile axis step, from the outward normal, as first written."""
    outward = -inward_normals(points, prev, nxt)
    along_x = np.abs(outward[:, 0]) >= np.abs(outward[:, 1])
    step = np.zeros((len(points), 2))
    step[along_x, 0] = np.sign(outward[along_x, 0])
    step[~along_x, 1] = np.sign(outward[~along_x, 1])
    step[~step.any(axis=1), 0] = 1.0  # a point with no normal: any axis, it will not move
    return step


def plain_last_object_pixel(is_object):
    t = np.arange(-PROFILE_HALF_LENGTH, PROFILE_HALF_LENGTH + 1)
    change = is_object[:, :-1] & ~is_object[:, 1:]
    change[:, :2] = False
    change[:, -2:] = False
    return change.any(axis=1), np.argmin(np.where(change, np.abs(t[:-1] + 0.5)[None], np.inf),
                                         axis=1)


def plain_refine_outlines(rgb, snakes, masks, mask_origins, min_contrast=24.0):
    """The sub-pixel outline as first written: points × profile × channel arrays, einsum,
    np.median, a bounds test per pixel. Returns the outlines and how many points were
    unmixed into three colours (to check that the scenes reach that branch)."""
    snakes = [np.asarray(points, dtype=np.float64) for points in snakes]
    refined = [points.copy() for points in snakes]
    chosen = [i for i, points in enumerate(snakes) if len(points) >= 3]
    if not chosen:
        return refined, 0
    counts = np.array([len(snakes[i]) for i in chosen])
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    snake = np.repeat(np.arange(len(chosen)), counts)
    local = np.arange(counts.sum()) - starts[snake]
    points = np.concatenate([snakes[i] for i in chosen])
    previous = points[starts[snake] + (local - 1) % counts[snake]]
    following_ = points[starts[snake] + (local + 1) % counts[snake]]
    count = len(points)
    height, width = rgb.shape[:2]
    step = plain_steps(points, previous, following_)
    t = np.arange(-PROFILE_HALF_LENGTH, PROFILE_HALF_LENGTH + 1)
    base = np.rint(points)
    pixels = base[:, None, :] + t[None, :, None] * step[:, None, :]
    x = np.clip(pixels[..., 0].astype(np.intp), 0, width - 1)
    y = np.clip(pixels[..., 1].astype(np.intp), 0, height - 1)
    colours = rgb[y, x].astype(np.float64)
    is_object = np.zeros(x.shape, bool)
    for k, i in enumerate(chosen):
        rows = snake == k
        mx, my = x[rows] - mask_origins[i][0], y[rows] - mask_origins[i][1]
        h, w = masks[i].shape
        inside = (mx >= 0) & (my >= 0) & (mx < w) & (my < h)
        is_object[rows] = inside & (masks[i][np.clip(my, 0, h - 1), np.clip(mx, 0, w - 1)] > 0)
    found, j = plain_last_object_pixel(is_object)
    for p in np.flatnonzero(found):  # on to the steepest step away from O, up to 2 px past
        away = np.abs(colours[p] - colours[p, j[p] - 2]).sum(axis=1)
        options = [k for k in range(j[p], j[p] + 3) if k <= len(t) - 4]
        j[p] = max(options, key=lambda k: (away[k + 1] - away[k], -k))
    rows = np.arange(count)
    inside_colour = colours[rows, j - 2]
    beyond = colours[rows, j + 3]
    window = colours[rows[:, None], j[:, None] + np.arange(-1, 3)[None]]
    first, second = colours[rows, j + 2], colours[rows, j + 3]
    uniform = np.abs(first - second).sum(axis=1) < min_contrast
    medians = np.empty((len(chosen), 3))
    for k in range(len(chosen)):
        own = snake == k
        pick = own & uniform
        medians[k] = np.median(second[pick if pick.any() else own], axis=0)
    surround = medians[snake]
    contrast, gap, offsets = inside_colour - beyond, surround - beyond, window - beyond[:, None]
    aa = np.einsum('pc,pc->p', contrast, contrast)
    gg = np.einsum('pc,pc->p', gap, gap)
    ag = np.einsum('pc,pc->p', contrast, gap)
    ab = np.einsum('pkc,pc->pk', offsets, contrast)
    gb = np.einsum('pkc,pc->pk', offsets, gap)
    floor = min_contrast ** 2
    usable = aa >= floor
    two = ab / np.where(usable, aa, 1.0)[:, None]
    determinant = aa * gg - ag * ag
    neighbour = (gg >= floor) & (determinant > 0.05 * aa * gg)
    three = (gg[:, None] * ab - ag[:, None] * gb) / np.where(neighbour, determinant, 1.0)[:, None]
    share = np.clip(np.where(neighbour[:, None], three, two), 0.0, 1.0)
    usable &= found
    edge = t[j - 1] - 0.5 + share.sum(axis=1)
    moved = np.where(usable[:, None], base + edge[:, None] * step, points)
    for k, i in enumerate(chosen):
        refined[i] = moved[starts[k]:starts[k] + counts[k]]
    return refined, int((neighbour & usable).sum())


# --- scenes -------------------------------------------------------------------------------

SIZE = (90, 120)  # (height, width)


def scene(rng):
    """An image of one to three objects (exact coverage, noise), a snake on each (off its
    outline by up to a pixel or two, whole or sub-pixel points, sometimes coincident ones,
    past the image border), and each object's mask cut to a region that may not hold it."""
    height, width = SIZE
    background = rng.uniform(0, 255, 3)
    image = np.broadcast_to(background, (height, width, 3)).astype(float)
    snakes, masks, origins = [], [], []
    centre = rng.uniform([-5, -5], [width + 5, height + 5])
    for _ in range(int(rng.integers(1, 4))):
        radius = rng.uniform(4, 30)
        outline = ellipse_outline(centre, (radius, radius * rng.uniform(0.5, 1.5)),
                                  rng.uniform(0, 180), 64)
        share = coverage(outline, SIZE, supersample=4)[..., None]
        image = image * (1 - share) + rng.uniform(0, 255, 3) * share
        count = int(rng.integers(3, 40))
        points = object_on_left(ellipse_outline(centre, (radius, radius), 0, count))
        points += rng.normal(0, rng.choice([0.0, 0.5, 1.5]), points.shape)
        if rng.random() < 0.5:
            points = np.rint(points)
        if rng.random() < 0.2:
            points[rng.integers(count)] = points[rng.integers(count)]
        mask = (share[..., 0] >= 0.5).astype(np.uint8) * 255
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
        x0, y0, x1, y1 = 0, 0, width, height
        if rng.random() < 0.3:  # a region that may cut the object (or miss it)
            x0, y0 = int(rng.integers(0, width // 2)), int(rng.integers(0, height // 2))
            x1, y1 = int(rng.integers(x0 + 1, width + 1)), int(rng.integers(y0 + 1, height + 1))
        snakes.append(points)
        masks.append(mask[y0:y1, x0:x1])
        origins.append((x0, y0))
        # the next object beside this one, sometimes a pixel or two from it
        centre = centre + rng.uniform(-1, 1, 2) * (2 * radius + rng.choice([1.0, 2.0, 15.0]))
    if rng.random() < 0.1:  # a snake too short to refine
        snakes.insert(0, rng.uniform(0, 50, (2, 2)))
        masks.insert(0, masks[0])
        origins.insert(0, origins[0])
    image += rng.normal(0, rng.choice([0.0, 2.0, 8.0]), image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8), snakes, masks, origins


def test_refine_outlines_equals_its_plain_version():
    rng = np.random.default_rng(20)
    moved = three_colour = 0
    for _ in range(400):
        rgb, snakes, masks, origins = scene(rng)
        for outlines in (snakes, [split_curved_segments(s, 0.1) for s in snakes]):
            fast = refine_outlines(rgb, outlines, masks, origins)
            plain, unmixed = plain_refine_outlines(rgb, outlines, masks, origins)
            for a, b, before in zip(fast, plain, outlines, strict=True):
                assert a.tobytes() == b.tobytes() and a.shape == b.shape  # to the bit
                moved += int((a != before).any(axis=1).sum())
            three_colour += unmixed
    assert moved > 5000 and three_colour > 500  # the scenes reach both branches


def test_refine_outlines_takes_frames_of_any_layout():
    rng = np.random.default_rng(21)
    rgb, snakes, masks, origins = scene(rng)
    wide = np.zeros((SIZE[0], SIZE[1] + 7, 3), np.uint8)
    wide[:, 3:-4] = rgb
    view = wide[:, 3:-4]  # not contiguous
    for a, b in zip(refine_outlines(view, snakes, masks, origins),
                    refine_outlines(rgb, snakes, masks, origins), strict=True):
        assert np.array_equal(a, b)




def test_outward_steps_are_the_axis_of_the_outward_normal(random_polygons):
    rng = np.random.default_rng(22)
    for points in random_polygons(rng, 2000):
        n = len(points)
        neighbours = np.stack(((np.arange(n) - 1) % n, (np.arange(n) + 1) % n))
        expected = plain_steps(points, preceding(points), following(points))
        assert np.array_equal(outward_steps(points, neighbours).T, expected)


def test_the_last_object_pixel_table_is_its_definition():
    length = 2 * PROFILE_HALF_LENGTH + 1
    profiles = (np.arange(1 << length)[:, None] >> np.arange(length)) & 1 > 0
    found, j = plain_last_object_pixel(profiles)
    bits = profiles[:, _SEARCHED] @ (1 << np.arange(_SEARCHED.stop - _SEARCHED.start))
    assert np.array_equal(_LAST_OBJECT[bits], np.where(found, j, 0))
    assert (j[found] > 0).all()  # so 0 can mean: none found


def polygons_to_clean(rng, count):
    """Snakes as the fit leaves them: mostly regular, some with spikes, short and long
    segments, coincident points."""
    for trial in range(count):
        n = int(rng.integers(3, 40))
        points = ellipse_outline(rng.uniform(20, 80, 2), rng.uniform(5, 40, 2),
                                 rng.uniform(0, 180), n)
        if trial % 2:
            points = np.rint(points)
        if trial % 3 == 0:
            points[rng.integers(n)] += rng.normal(0, 15, 2)  # a spike
        if trial % 4 == 0:
            k = rng.integers(n)
            points[k] = points[(k + 1) % n] + rng.normal(0, 0.5, 2)  # a short segment
        if trial % 11 == 0:
            points[rng.integers(n)] = points[rng.integers(n)]
        yield points


@pytest.mark.parametrize(('turn', 'low', 'high'), [(120.0, 3.0, 12.0), (90.0, 1.0, 4.0),
                                                   (150.0, 5.0, 10.0)])
def test_clean_up_and_splitting_equal_their_plain_versions(turn, low, high):
    rng = np.random.default_rng(23)
    changed = {'folds': 0, 'resample': 0, 'split': 0}
    for points in polygons_to_clean(rng, 500):
        unfolded = remove_folds(points, turn)
        assert unfolded.tobytes() == plain_remove_folds(points, turn).tobytes()
        resampled = resample(unfolded, low, high)
        assert resampled.tobytes() == plain_resample(unfolded, low, high).tobytes()
        for sagitta in (0.1, 0.5):
            split = split_curved_segments(resampled, sagitta)
            assert split.tobytes() == plain_split_curved_segments(resampled, sagitta).tobytes()
        assert centroid(resampled).tobytes() == plain_centroid(resampled).tobytes()
        incoming, outgoing = points - preceding(points), following(points) - points
        assert np.array_equal(turn_cosine(incoming, outgoing),
                              plain_turn_cosine(incoming, outgoing))
        changed['folds'] += len(unfolded) != len(points)
        changed['resample'] += len(resampled) != len(unfolded)
        changed['split'] += len(split) != len(resampled)
    assert min(changed.values()) > 20  # every function had work to do, not only fast paths


def test_split_segments_of_nothing_is_nothing():
    points = np.zeros((0, 2))
    assert _split_segments(points, np.zeros(0, int)) is points
    assert resample(points, 3.0, 12.0).shape == (0, 2)


def test_border_fraction_is_the_share_of_points_on_the_border():
    rng = np.random.default_rng(24)
    for _ in range(500):
        snake = rng.uniform(-3, 30, (int(rng.integers(3, 20)), 2))
        if rng.random() < 0.5:
            snake = np.rint(snake)
        on_border = (snake <= 0).any(axis=1) | (snake >= (24, 27)).any(axis=1)
        assert _border_fraction(snake, 25, 28) == float(on_border.mean())


def test_the_tracker_gives_the_same_results_without_its_centroid_cache():
    rng = np.random.default_rng(25)
    height, width = 120, 160
    frames = []
    for k in range(8):
        outline = disc_outline((50 + 3 * k, 60 + k), 25)
        share = coverage(outline, (height, width), supersample=4)[..., None]
        frame = 60.0 * (1 - share) + np.array([220.0, 60.0, 40.0]) * share
        frames.append(np.clip(np.rint(frame + rng.normal(0, 4, frame.shape)), 0,
                              255).astype(np.uint8))
    spec = ObjectSpec('disc', polygon=disc_outline((50, 60), 30, 24))
    cached, fresh = SnakeTracker([spec]), SnakeTracker([spec], TrackerParameters())
    for frame in frames:
        fresh._states['disc'].snake_centre = None  # computed anew from the snake
        for a, b in zip(cached.process(frame), fresh.process(frame), strict=True):
            assert a.polygon.tobytes() == b.polygon.tobytes()
            assert (a.level, a.message, a.area, a.colour_fraction, a.edge_fraction) == \
                (b.level, b.message, b.area, b.colour_fraction, b.edge_fraction)
        assert cached._states['disc'].velocity.tobytes() == \
            fresh._states['disc'].velocity.tobytes()
    assert np.abs(cached._states['disc'].velocity).sum() > 1  # it did move
