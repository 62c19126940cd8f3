"""Polygons: validation, winding, resampling, intersections, inside tests."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_common.polygons import (
    InvalidPolygonError,
    as_polygon,
    centroid,
    object_on_left,
    points_in_polygon,
    segments_intersect,
    signed_area,
)
from grasp_testing.synthetic_images import disc_outline
from grasp_vision_snakes.algorithm.geometry import (
    remove_folds,
    resample,
    resample_evenly,
    segment_lengths,
    self_intersecting_segments,
    split_curved_segments,
)
from grasp_vision_snakes.algorithm.segmentation_scores import boundary_distances

SQUARE = np.array([[0, 0], [0, 10], [10, 10], [10, 0]], float)  # the tracker's winding


# --- as_polygon -----------------------------------------------------------------------------

@pytest.mark.parametrize(('points', 'message'), [
    ([], 'at least 3 distinct points, got 0'),
    ([[0, 0], [5, 5]], 'at least 3 distinct points, got 2'),
    ([[0, 0], [5, 5], [5, 5], [0, 0]], 'at least 3 distinct points, got 2'),  # repeats dropped
    ([[0, 0], [np.nan, 5], [5, 0]], 'NaN or infinite'),
    ([[0, 0], [np.inf, 5], [5, 0]], 'NaN or infinite'),
    ([[0, 0], [1, 1], [2, 2], [3, 3]], 'no area'),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], r'\(N, 2\) points, got shape \(3, 3\)'),
    (np.zeros((2, 3, 2)), r'\(N, 2\) points, got shape \(2, 3, 2\)'),
    ([0, 0, 1, 0, 0], 'even count, got 5'),
])
def test_as_polygon_rejects_what_cannot_be_a_snake(points, message):
    with pytest.raises(InvalidPolygonError, match=message):
        as_polygon(points)


def test_invalid_polygon_error_is_a_value_error():
    assert issubclass(InvalidPolygonError, ValueError)
    with pytest.raises(ValueError):
        as_polygon([[0, 0], [1, 1]])


def test_as_polygon_accepts_flat_lists_and_drops_repeats():
    polygon = as_polygon([0, 0, 0, 10, 10, 10, 10, 0])
    assert polygon.shape == (4, 2) and polygon.dtype == np.float64
    assert np.array_equal(polygon, SQUARE)
    closed = as_polygon([[0, 0], [0, 10], [0, 10], [10, 10], [10, 0], [0, 0]])
    assert len(closed) == 4  # the repeated point and the repeated first point dropped
    assert np.array_equal(np.roll(closed, 1, axis=0), SQUARE)  # the same cycle
    source = SQUARE.copy()
    as_polygon(source)[0] = 99  # a copy, not a view
    assert source[0, 0] == 0


def test_as_polygon_min_points():
    with pytest.raises(InvalidPolygonError, match='at least 5'):
        as_polygon(SQUARE, min_points=5)


# --- winding --------------------------------------------------------------------------------

def test_signed_area_is_negative_in_the_trackers_winding():
    assert signed_area(SQUARE) == pytest.approx(-100.0)
    assert signed_area(SQUARE[::-1]) == pytest.approx(100.0)


def test_object_on_left_normalises_either_winding():
    for polygon in (SQUARE, SQUARE[::-1], disc_outline((3, 4), 5)[::-1]):
        fixed = object_on_left(polygon)
        assert signed_area(fixed) < 0
        assert abs(signed_area(fixed)) == pytest.approx(abs(signed_area(polygon)))
    assert np.array_equal(object_on_left(SQUARE[::-1]), SQUARE[::-1][::-1])
    assert np.array_equal(object_on_left(SQUARE), SQUARE)


def test_centroid_either_winding():
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    expected = (2 * np.array([1.0, 0.5]) + np.array([0.5, 1.5])) / 3
    assert centroid(ell) == pytest.approx(expected)
    assert centroid(ell[::-1]) == pytest.approx(expected)


# --- resampling -----------------------------------------------------------------------------

def test_resample_splits_long_segments_evenly():
    out = resample(SQUARE * 3, 3.0, 12.0)  # sides of 30 px: 3 pieces of 10
    assert len(out) == 12
    assert segment_lengths(out) == pytest.approx(np.full(12, 10.0))
    assert signed_area(out) == pytest.approx(signed_area(SQUARE * 3))  # same shape
    assert boundary_distances(out, SQUARE * 3).max() == pytest.approx(0.0, abs=1e-12)


def test_resample_removes_points_that_crowd_their_neighbours():
    # (12, 10) is 2 px from both neighbours: its two segments add up to 4 < 2·3.
    polygon = np.array([[0, 0], [0, 10], [10, 10], [12, 10], [14, 10], [22, 10], [22, 0]],
                       float)
    out = resample(polygon, 3.0, 12.0)
    assert not np.any(np.all(out == [12, 10], axis=1))
    assert np.any(np.all(out == [10, 10], axis=1)) and np.any(np.all(out == [14, 10], axis=1))
    lengths = segment_lengths(out)
    assert lengths.max() <= 12.0 and lengths.min() >= 3.0
    assert len(out) == len(polygon) - 1 + 1  # one removed, the 22 px closing side split


def test_resample_removes_every_other_point_of_a_crowded_run():
    # Neighbours of a removed point are kept: never two neighbours at once.
    polygon = np.array([[0, 0], [0, 10], [10, 10], [12, 10], [14, 10], [16, 10], [18, 10],
                        [28, 10], [28, 0], [14, 0]], float)
    out = resample(polygon, 3.0, 12.0)
    removed = [tuple(q) for q in polygon if not np.any(np.all(out == q, axis=1))]
    assert removed  # something was thinned
    index = [int(np.flatnonzero(np.all(polygon == q, axis=1))[0]) for q in removed]
    assert np.all(np.diff(index) > 1)


def test_resample_never_leaves_a_segment_longer_than_max_length():
    rng = np.random.default_rng(3)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 40))
    polygon = object_on_left(np.column_stack([40 * np.cos(angles), 40 * np.sin(angles)]))
    for _ in range(10):
        polygon = resample(polygon, 3.0, 12.0)
    assert segment_lengths(polygon).max() <= 12.0 + 1e-9
    assert len(polygon) >= 3


def test_resample_never_leaves_fewer_than_three_points():
    tiny = np.array([[0, 0], [0, 1], [1, 1], [1, 0]], float)
    assert len(resample(tiny, 3.0, 12.0)) >= 3


def test_resample_checks_its_bounds():
    with pytest.raises(ValueError, match='2 \\* min_length <= max_length'):
        resample(SQUARE, 5.0, 8.0)
    with pytest.raises(ValueError):
        resample(SQUARE, 0.0, 8.0)


def test_resample_removes_a_short_segment_between_long_ones():
    polygon = np.array([[0, 0], [10, 0], [11, 0], [21, 0], [21, 20], [0, 20]], float)
    assert segment_lengths(resample(polygon, 3.0, 12.0)).min() >= 3.0


def test_resample_thins_a_uniformly_dense_snake():
    dense = disc_outline((0, 0), 6.0, 40)  # 40 points 0.94 px apart
    out = dense
    for _ in range(10):
        out = resample(out, 3.0, 12.0)
    assert segment_lengths(out).min() >= 3.0


def test_resample_evenly():
    out = resample_evenly(SQUARE, 8)
    assert len(out) == 8
    assert segment_lengths(out) == pytest.approx(np.full(8, 5.0))
    assert tuple(out[0]) == (0.0, 0.0)


def test_remove_folds_drops_a_spike_but_not_corners():
    spiky = np.array([[0, 0], [0, 10], [5, 10], [5.2, 20], [5.4, 10], [10, 10], [10, 0]],
                     float)
    out = remove_folds(spiky, 120.0)
    assert len(out) == len(spiky) - 1
    assert not np.any(np.all(out == [5.2, 20], axis=1))
    assert np.array_equal(remove_folds(SQUARE, 120.0), SQUARE)  # right angles stay


# --- segments_intersect ---------------------------------------------------------------------

def p(*xy):
    return np.array(xy, float)


@pytest.mark.parametrize(('a0', 'a1', 'b0', 'b1', 'expected'), [
    (p(0, 0), p(10, 10), p(0, 10), p(10, 0), True),  # an X
    (p(0, 0), p(10, 0), p(0, 1), p(10, 1), False),  # parallel
    (p(0, 0), p(10, 0), p(10, 0), p(10, 5), True),  # touching end to end
    (p(0, 0), p(10, 0), p(5, 0), p(5, 5), True),  # a T: an end on the other's interior
    (p(0, 0), p(10, 0), p(5, 0.1), p(5, 5), False),  # almost a T
    (p(0, 0), p(10, 0), p(5, 0), p(15, 0), True),  # collinear, overlapping
    (p(0, 0), p(10, 0), p(11, 0), p(15, 0), False),  # collinear, apart
    (p(0, 0), p(10, 0), p(10, 0), p(15, 0), True),  # collinear, sharing an end
    (p(0, 0), p(0, 10), p(-5, 20), p(5, 20), False),  # would cross if it were longer
    (p(0, 0), p(10, 0), p(4, 0), p(4, 0), True),  # a point on the segment
    (p(0, 0), p(10, 0), p(4, 1), p(4, 1), False),  # a point off it
])
def test_segments_intersect_hand_cases(a0, a1, b0, b1, expected):
    assert bool(segments_intersect(a0, a1, b0, b1)) is expected
    assert bool(segments_intersect(b0, b1, a0, a1)) is expected
    assert bool(segments_intersect(a1, a0, b1, b0)) is expected


def test_segments_intersect_broadcasts_all_pairs():
    starts = np.array([[0, 0], [0, 5], [20, 20]], float)
    ends = np.array([[10, 10], [10, 5], [30, 20]], float)
    hits = segments_intersect(starts[:, None], ends[:, None], starts[None], ends[None])
    assert hits.shape == (3, 3)
    assert hits.tolist() == [[True, True, False], [True, True, False], [False, False, True]]


def test_self_intersecting_segments():
    assert not self_intersecting_segments(SQUARE).any()
    assert not self_intersecting_segments(disc_outline((0, 0), 10, 30)).any()
    bow_tie = np.array([[0, 0], [10, 10], [10, 0], [0, 10]], float)
    assert self_intersecting_segments(bow_tie).tolist() == [True, False, True, False]


# --- points_in_polygon ----------------------------------------------------------------------

def test_points_in_polygon():
    ell = np.array([[0, 0], [0, 20], [20, 20], [20, 10], [10, 10], [10, 0]], float)
    inside = np.array([[5, 5], [5, 15], [15, 15], [1, 19]], float)
    outside = np.array([[15, 5], [25, 5], [-1, 5], [5, 25], [19, 9]], float)
    assert points_in_polygon(inside, ell).all()
    assert not points_in_polygon(outside, ell).any()
    assert points_in_polygon(inside, ell[::-1]).all()  # either winding


@pytest.mark.parametrize('radius', [8.0, 16.0, 40.0])
def test_curved_segments_are_split_until_their_chords_would_hug_the_arc(radius):
    # Points about 8 px apart on a circle, as a converged snake has them. The new points lie
    # on the chords (the tracker then moves them onto the edge): what is checked is that the
    # pieces are short enough for a chord of that length to lie within 0.1 px of the arc,
    # ℓ²/(8r) ≤ 0.1, give or take the curvature estimate.
    count = max(int(2 * np.pi * radius / 8), 6)
    exact = disc_outline((50.3, 60.7), radius, count)
    split = split_curved_segments(exact, 0.1)
    assert segment_lengths(exact).max() ** 2 / (8 * radius) > 0.15  # before: too long
    assert segment_lengths(split).max() ** 2 / (8 * radius) < 0.12
    assert {tuple(p) for p in exact} <= {tuple(p) for p in split}  # every point kept
    # on whole pixels, as the tracker has them: split about as much (no runaway)
    assert len(split_curved_segments(np.rint(exact), 0.1)) <= 1.5 * len(split)


def test_straight_sides_keep_their_points():
    # a rectangle's sides with whole-pixel noise: no point added on them; the corners, where
    # the contour does turn, get a few on their two segments either side
    rng = np.random.default_rng(0)
    top = np.column_stack([np.arange(10, 200, 8), 20 + rng.integers(-1, 2, 24) * 0.5])
    right = np.column_stack([200 + rng.integers(-1, 2, 12) * 0.5, np.arange(20, 116, 8)])
    bottom = np.column_stack([np.arange(200, 10, -8), 116 + rng.integers(-1, 2, 24) * 0.5])
    left = np.column_stack([10 + rng.integers(-1, 2, 12) * 0.5, np.arange(116, 20, -8)])
    rectangle = np.vstack([top, right, bottom, left])
    split = split_curved_segments(rectangle, 0.1)
    added = {tuple(p) for p in split} - {tuple(p) for p in rectangle}
    assert len(split) <= len(rectangle) + 4 * 10
    corners = np.array([[10, 20], [200, 20], [200, 116], [10, 116]], float)
    for point in added:
        assert np.hypot(*(corners - point).T).min() < 2 * 8 + 1
    with pytest.raises(ValueError):
        split_curved_segments(rectangle, 0.0)
