"""The greedy iteration's fast paths compute exactly what the paper's terms define.

``greedy.greedy_step``, the energy terms and the validation pass are written for few numpy
calls (per-fit constants, x/y planes, one stack of normalised terms, in-place arithmetic, box
tests before exact ones). Here each is checked, to the bit, against plain versions written
one term and one numpy call at a time (the way they were first written): equal energies,
not merely close, since a last-bit difference can flip a tie between two window positions.
"""

from __future__ import annotations

import numpy as np
import pytest

from grasp_common.polygons import following, preceding, segments_intersect, vector_length
from grasp_testing.synthetic_images import draw_l_shape, ellipse_outline
from grasp_vision_snakes.algorithm.colour_model import learn_hsv_range
from grasp_vision_snakes.algorithm.energies import (
    WindowVectors,
    balloon_energy,
    classify_regions,
    continuity_energy,
    curvature_energy,
    inward_normals,
    inward_normals_of,
    normalise_image,
    normalise_window,
    normalise_windows,
    window_offsets,
)
from grasp_vision_snakes.algorithm.features import Region, compute_feature_maps
from grasp_vision_snakes.algorithm.geometry import turn_cosine
from grasp_vision_snakes.algorithm.greedy import (
    GreedyParameters,
    SnakeBatch,
    StepResult,
    _FitConstants,
    _offending_moves,
    greedy_step,
    keep_valid_moves,
    winding_of,
)

SIZE = (160, 120)


def plain_continuity(vectors, mean_spacing):
    d = mean_spacing[:, None]
    energy = np.maximum(np.abs(d - vectors.back_length), np.abs(d - vectors.forward_length))
    return np.where(energy - 0.1 * d > 0.0, energy, 0.0)


def plain_curvature(vectors):
    back, forward = vectors.back, vectors.forward
    lengths = vectors.back_length * vectors.forward_length
    dot = back[..., 0] * forward[..., 0] + back[..., 1] * forward[..., 1]
    with np.errstate(divide='ignore', invalid='ignore'):
        energy = 2.0 - 2.0 * dot / lengths
    return np.where(lengths > 0, energy, 4.0)


def plain_inward_normals(points, prev, nxt):
    to_prev, to_next = prev - points, nxt - points
    with np.errstate(divide='ignore', invalid='ignore'):
        bisector = np.nan_to_num(
            to_prev / vector_length(to_prev)[:, None] + to_next / vector_length(to_next)[:, None]
        )
    chord = nxt - prev
    left = np.column_stack([chord[:, 1], -chord[:, 0]])
    straight = vector_length(bisector) < 1e-9
    bisector[straight] = left[straight]
    side = bisector[:, 0] * left[:, 0] + bisector[:, 1] * left[:, 1]
    bisector[side < 0] *= -1.0
    length = vector_length(bisector)[:, None]
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(length > 0, bisector / length, 0.0)


def plain_regions(fraction, threshold):
    region = np.zeros(fraction.shape, dtype=np.int8)
    region[fraction > threshold] = 1
    region[fraction < 1.0 - threshold] = -1
    return region


def plain_balloon(offsets, normals, regions):
    side = normals[:, :1] * offsets[:, 0] + normals[:, 1:] * offsets[:, 1]  # n·o
    return regions[:, None].astype(np.float64) * np.sign(side)


def term_by_term_step(points, batch, maps, params, offsets, image_size):
    """The iteration's energies as equation 2 reads, one term and one numpy call at a time."""
    prev, nxt = points[batch.prev], points[batch.next]
    width, height = image_size
    candidates = points[:, None, :] + offsets[None]
    np.clip(candidates[..., 0], 0, width - 1, out=candidates[..., 0])
    np.clip(candidates[..., 1], 0, height - 1, out=candidates[..., 1])
    segment = vector_length(nxt - points)
    mean_spacing = (batch.per_snake_sum(segment) / batch.counts)[batch.snake]
    vectors = WindowVectors.of(candidates, prev, nxt)
    continuity = normalise_window(plain_continuity(vectors, mean_spacing),
                                  params.continuity_floor)
    raw_curvature = plain_curvature(vectors)
    curvature = normalise_window(raw_curvature, params.curvature_floor)
    edge = maps.edge[maps.flat_index(batch.snake[:, None], candidates)]
    image = normalise_image(edge, params.image_floor)
    fraction = maps.fraction[maps.flat_index(batch.snake, points)]
    regions = plain_regions(fraction, params.balloon_threshold)
    balloon = plain_balloon(offsets, plain_inward_normals(points, prev, nxt), regions)
    beta = np.full(len(points), params.beta)
    if params.corner_relaxation:
        here = raw_curvature[:, 0]
        corner = ((here >= here[batch.prev]) & (here >= here[batch.next])
                  & (here > params.corner_curvature) & (edge[:, 0] > params.corner_edge))
        beta[corner] = 0.0
    total = (params.alpha * continuity + beta[:, None] * curvature
             + params.gamma * image + params.delta * balloon)
    best = np.argmin(total, axis=1)
    rows = np.arange(len(points))
    best[total[rows, best] > total[:, 0] - params.min_energy_gain] = 0
    return candidates, total, candidates[rows, best]


def scene():
    """A noisy L, two snakes on it (one crossing the image border) and one off it."""
    frame, _ = draw_l_shape((35, 20), 70, 26, (200, 40, 40), size=SIZE, noise_sigma=8.0)
    rng = np.random.default_rng(3)
    snakes = [
        ellipse_outline((50, 60), (12, 30), 10, 19) + rng.normal(0, 0.7, (19, 2)),
        ellipse_outline((150, 100), (15, 12), 0, 11),  # past the right and bottom edges
        ellipse_outline((120, 30), (10, 10), 0, 9),
    ]
    snakes[0][::4] = np.round(snakes[0][::4]) + 0.5  # half pixels: rint rounds to even
    colour = learn_hsv_range(frame, snakes[0])
    return frame, snakes, colour


@pytest.mark.parametrize('params', [
    GreedyParameters(),
    GreedyParameters(window=3, corner_relaxation=False),
    GreedyParameters(window=7, alpha=0.3, beta=2.0, gamma=0.5, delta=1.5, min_energy_gain=0.0,
                     continuity_floor=1e-6, curvature_floor=1e-6, image_floor=1e-6),
    GreedyParameters(corner_curvature=0.2, corner_edge=10.0),  # corners everywhere
], ids=['paper', 'window3-no-corners', 'window7-weights', 'many-corners'])
def test_greedy_step_equals_the_term_by_term_energy(params):
    frame, snakes, colour = scene()
    regions = [Region.around(s, 24, frame.shape) for s in snakes]
    maps = compute_feature_maps(frame, regions, [colour] * len(snakes), params.window)
    batch = SnakeBatch.of(snakes)
    points = np.concatenate(snakes)
    offsets = window_offsets(params.window)
    step = greedy_step(points, batch, maps, params, offsets, SIZE)
    candidates, energies, proposed = term_by_term_step(points, batch, maps, params, offsets,
                                                       SIZE)
    assert np.array_equal(step.candidates, candidates)
    assert np.array_equal(step.energies, energies)  # to the bit
    assert np.array_equal(step.proposed, proposed)
    assert (step.proposed != points).any()  # the snakes do move: a step worth comparing


def test_fit_constants_look_up_the_pixels_flat_index_does():
    frame, snakes, colour = scene()
    regions = [Region.around(s, 5, frame.shape) for s in snakes]  # small: clamping happens
    maps = compute_feature_maps(frame, regions, [colour] * len(snakes), 5)
    batch = SnakeBatch.of(snakes)
    offsets = window_offsets(5)
    fixed = _FitConstants(batch, maps, GreedyParameters(), offsets, SIZE)
    points = np.concatenate(snakes)
    xy = points[:, None, :] + 3 * offsets[None]  # reaching past the regions and the image
    xy[::5] = -xy[::5]
    expected = maps.flat_index(batch.snake[:, None], xy)
    assert np.array_equal(fixed.flat_index(xy.transpose(2, 1, 0)), expected.T)


def test_normalise_windows_is_normalise_window_and_the_negated_image_term():
    rng = np.random.default_rng(1)
    terms = rng.uniform(0, 4, (3, 12, 25)) * rng.uniform(0, 1, (1, 12, 1))
    terms[2] = np.round(terms[2] * 300)  # edge strengths: integers
    floors = np.array([1.0, 0.5, 20.0]).reshape(3, 1, 1)
    out = normalise_windows(terms, floors, np.empty_like(terms))
    assert np.array_equal(out[0], normalise_window(terms[0], 1.0))
    assert np.array_equal(out[1], normalise_window(terms[1], 0.5))
    assert np.array_equal(-out[2], normalise_image(terms[2], 20.0))


def test_energy_terms_equal_their_plain_versions(random_polygons):
    rng = np.random.default_rng(7)
    offsets = window_offsets(5)
    for points in random_polygons(rng, 300):
        prev, nxt = preceding(points), following(points)
        normals = plain_inward_normals(points, prev, nxt)
        around = np.stack((prev, nxt)) - points
        for fast in (inward_normals(points, prev, nxt),
                     inward_normals_of(around, vector_length(around), nxt - prev)):
            assert np.array_equal(fast, normals)
            assert np.array_equal(np.signbit(fast), np.signbit(normals))
        vectors = WindowVectors.of(points[:, None, :] + offsets[None], prev, nxt)
        spacing = rng.uniform(0.5, 12, len(points))
        assert np.array_equal(continuity_energy(vectors, spacing),
                              plain_continuity(vectors, spacing))
        assert np.array_equal(curvature_energy(vectors), plain_curvature(vectors))
        fraction = rng.choice(np.float32([0.0, 0.05, 0.1, 0.5, 0.9, 0.95, 1.0]), len(points))
        regions = classify_regions(fraction, 0.9)
        assert np.array_equal(regions, plain_regions(fraction, 0.9))
        assert np.array_equal(balloon_energy(offsets, normals, regions),
                              plain_balloon(offsets, normals, regions))


def test_following_and_preceding_are_np_roll():
    values = np.arange(12.0).reshape(6, 2)
    assert np.array_equal(following(values), np.roll(values, -1, axis=0))
    assert np.array_equal(preceding(values), np.roll(values, 1, axis=0))
    assert np.array_equal(following(np.array([True, False])), [False, True])


def plain_offending_moves(old, new, batch, min_spacing, min_cosine):
    """The validation test on all pairs of segments at once, as first written."""
    following_ = batch.next
    moved = np.any(new != old, axis=1)
    if not moved.any():
        return moved
    bad_segment = vector_length(new[following_] - new) < min_spacing
    tested = np.flatnonzero(moved | moved[following_])
    ends = new[following_]
    hits = segments_intersect(new[tested][:, None], ends[tested][:, None], new[None], ends[None])
    other = np.arange(len(new))[None]
    hits &= batch.snake[tested][:, None] == batch.snake[other]
    hits &= (other != tested[:, None]) & (other != following_[tested][:, None])
    hits &= following_[other] != tested[:, None]
    bad_segment[tested] |= hits.any(axis=1)
    bad_segment |= hits.any(axis=0)

    def cosines(points):
        return turn_cosine(points - points[batch.prev], points[batch.next] - points)

    folds = (cosines(new) < min_cosine) & (cosines(old) >= min_cosine)
    bad_segment |= folds | folds[following_]
    offending = (bad_segment | bad_segment[batch.prev]) & moved
    flipped = np.sign(batch.signed_areas(new)) != np.sign(batch.signed_areas(old))
    return offending | (flipped[batch.snake] & moved)


def test_offending_moves_equal_the_all_pairs_test():
    rng = np.random.default_rng(11)
    found = 0
    for _ in range(300):
        snakes = [np.round(ellipse_outline(rng.uniform(10, 50, 2), rng.uniform(3, 12, 2),
                                           rng.uniform(0, 180), int(rng.integers(4, 16))))
                  for _ in range(int(rng.integers(1, 4)))]
        old = np.concatenate(snakes)
        new = old + rng.integers(-3, 4, old.shape) * (rng.random((len(old), 1)) < 0.5)
        batch = SnakeBatch.of(snakes)
        for spacing, turn in ((0.5, 120.0), (2.0, 100.0)):
            cosine = np.cos(np.radians(turn))
            offending = _offending_moves(old, new, batch, spacing, cosine,
                                         winding_of(old, batch))
            assert np.array_equal(offending, plain_offending_moves(old, new, batch, spacing,
                                                                   cosine))
            found += offending.sum()
    assert found > 100  # the cases do have offending moves


def test_keep_valid_moves_accepts_any_step_layout():
    """A StepResult built by hand (C-ordered, few candidates) validates like greedy_step's."""
    old = np.array([[0, 0], [0, 30], [0, 60], [20, 60], [20, 30], [20, 0]], float)
    candidates = np.repeat(old[:, None], 2, axis=1)
    candidates[1, 1] = (30, 30)  # crosses the right side
    candidates[4, 1] = (15, 30)
    energies = np.zeros((6, 2))
    energies[[1, 4], 1] = -1.0
    step = StepResult(candidates, energies, candidates[np.arange(6), np.argmin(energies, 1)])
    new = keep_valid_moves(old, step, SnakeBatch.of([old]), 0.5, 120.0)
    assert np.array_equal(new[1], old[1]) and np.array_equal(new[4], (15, 30))
