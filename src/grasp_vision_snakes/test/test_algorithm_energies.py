"""Each energy term of the paper (section IV-A) on hand-built points.

The paper's vectors are backward differences, v_i = p_i − p_{i−1} and v_{i+1} = p_{i+1} − p_i;
``WindowVectors.of(candidates, prev, nxt)`` builds them for every candidate position c of p_i.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from grasp_common.polygons import points_in_polygon, signed_area
from grasp_testing.synthetic_images import disc_outline, l_shape_outline
from grasp_vision_snakes.algorithm.energies import (
    EDGE,
    INSIDE,
    OUTSIDE,
    WindowVectors,
    balloon_energy,
    classify_regions,
    continuity_energy,
    curvature_energy,
    inward_normals,
    normalise_image,
    normalise_window,
    window_offsets,
)
from grasp_vision_snakes.algorithm.features import edge_strength


def vectors_for(candidates, prev, nxt):
    """WindowVectors of one point with the given candidate positions."""
    return WindowVectors.of(
        np.asarray(candidates, float)[None], np.asarray(prev, float)[None],
        np.asarray(nxt, float)[None],
    )


# --- window_offsets -------------------------------------------------------------------------

@pytest.mark.parametrize('window', [3, 5, 7])
def test_window_offsets_cover_the_window_centre_first_nearest_first(window):
    offsets = window_offsets(window)
    half = window // 2
    assert offsets.shape == (window * window, 2)
    assert tuple(offsets[0]) == (0.0, 0.0)
    grid = {(x, y) for x in range(-half, half + 1) for y in range(-half, half + 1)}
    assert {tuple(map(int, o)) for o in offsets} == grid
    distance = np.hypot(offsets[:, 0], offsets[:, 1])
    assert np.all(np.diff(distance) >= 0)


def test_window_offsets_of_three():
    offsets = window_offsets(3)
    assert {tuple(o) for o in offsets[1:5]} == {(1, 0), (-1, 0), (0, 1), (0, -1)}
    assert {tuple(o) for o in offsets[5:]} == {(1, 1), (-1, 1), (1, -1), (-1, -1)}


@pytest.mark.parametrize('window', [-3, 0, 1, 2, 4, 6])
def test_window_offsets_need_an_odd_window_of_at_least_three(window):
    with pytest.raises(ValueError, match='odd and at least 3'):
        window_offsets(window)


# --- continuity, equations 3 and 4 ----------------------------------------------------------

def test_continuity_is_the_larger_deviation_from_the_mean_spacing():
    # p_{i-1} = (0, 0), p_{i+1} = (20, 0), d̄ = 10
    candidates = [[10, 0], [12, 0], [8, 0], [10, 5], [14, 0], [0, 3]]
    energy = continuity_energy(vectors_for(candidates, [0, 0], [20, 0]), np.array([10.0]))[0]
    expected = [
        0.0,  # |v_i| = |v_{i+1}| = 10
        2.0,  # 12 and 8: max(2, 2)
        2.0,  # 8 and 12: no directional bias
        np.hypot(10, 5) - 10,  # 11.18 both sides
        4.0,  # 14 and 6
        abs(10 - np.hypot(20, 3)),  # 3 and 20.22: max(7, 10.22)
    ]
    assert energy == pytest.approx(expected)


def test_continuity_dead_zone_of_a_tenth_of_the_mean_spacing():
    # d̄ = 10: deviations up to 0.1·d̄ = 1 px are zeroed (eq. 4), above it they count in full
    candidates = [[10.5, 0], [10.999, 0], [11, 0], [11.001, 0], [11.5, 0]]
    energy = continuity_energy(vectors_for(candidates, [0, 0], [20, 0]), np.array([10.0]))[0]
    assert energy == pytest.approx([0.0, 0.0, 0.0, 1.001, 1.5])


def test_continuity_matches_the_papers_formula_on_random_points():
    rng = np.random.default_rng(7)
    candidates = rng.uniform(-20, 20, (5, 9, 2))
    prev, nxt = rng.uniform(-20, 20, (5, 2)), rng.uniform(-20, 20, (5, 2))
    spacing = rng.uniform(2, 15, 5)
    energy = continuity_energy(WindowVectors.of(candidates, prev, nxt), spacing)
    for p in range(5):
        for k in range(9):
            v_i = candidates[p, k] - prev[p]
            v_next = nxt[p] - candidates[p, k]
            d = spacing[p]
            e = max(abs(d - np.linalg.norm(v_i)), abs(d - np.linalg.norm(v_next)))
            assert energy[p, k] == pytest.approx(e if e - 0.1 * d > 0 else 0.0)


# --- curvature, equation 5 ------------------------------------------------------------------

def test_curvature_straight_right_angle_and_reversal():
    # p_{i-1} = (0, 0); the candidate c and p_{i+1} make the turn at c
    straight = curvature_energy(vectors_for([[10, 0]], [0, 0], [20, 0]))[0, 0]
    right_angle = curvature_energy(vectors_for([[10, 0]], [0, 0], [10, 7]))[0, 0]
    reversal = curvature_energy(vectors_for([[10, 0]], [0, 0], [5, 0]))[0, 0]
    assert straight == pytest.approx(0.0)
    assert right_angle == pytest.approx(2.0)
    assert reversal == pytest.approx(4.0)


def test_curvature_does_not_depend_on_segment_lengths_and_is_2_minus_2cos():
    for angle in (0.0, 30.0, 60.0, 90.0, 135.0, 179.0):
        turn = np.radians(angle)
        for length in (1.0, 10.0):
            nxt = [10 + length * np.cos(turn), length * np.sin(turn)]
            energy = curvature_energy(vectors_for([[10, 0]], [3, 0], nxt))[0, 0]
            assert energy == pytest.approx(2 - 2 * np.cos(turn))
            u = np.array([1.0, 0.0])
            w = np.array([np.cos(turn), np.sin(turn)])
            assert energy == pytest.approx(np.sum((u - w) ** 2))  # the paper's |u − w|²


def test_curvature_of_a_candidate_on_a_neighbour_is_the_maximum():
    energy = curvature_energy(vectors_for([[0, 0], [20, 0]], [0, 0], [20, 0]))[0]
    assert energy == pytest.approx([4.0, 4.0])


# --- balloon --------------------------------------------------------------------------------

def trackers_square():
    """(0,0) → (0,10) → (10,10) → (10,0): on screen down, right, up: counter-clockwise."""
    return np.array([[0, 0], [0, 5], [0, 10], [5, 10], [10, 10], [10, 5], [10, 0], [5, 0]],
                    float)


def normals_of(polygon):
    return inward_normals(polygon, np.roll(polygon, 1, axis=0), np.roll(polygon, -1, axis=0))


def test_inward_normal_points_to_the_left_of_the_travel_direction():
    square = trackers_square()
    assert signed_area(square) < 0  # the tracker's winding
    normals = normals_of(square)
    # going down the left side (+y on screen) the object is on the left, which is +x
    assert normals[1] == pytest.approx([1.0, 0.0])
    assert normals[3] == pytest.approx([0.0, -1.0])  # bottom side: object above
    assert normals[5] == pytest.approx([-1.0, 0.0])
    assert normals[7] == pytest.approx([0.0, 1.0])
    # at a corner: the bisector of the angle p_{i-1} p_i p_{i+1}, into the object
    assert normals[2] == pytest.approx([np.sqrt(0.5), -np.sqrt(0.5)])
    assert normals[0] == pytest.approx([np.sqrt(0.5), np.sqrt(0.5)])


@pytest.mark.parametrize('polygon', [
    disc_outline((0, 0), 10, 12),
    l_shape_outline((0, 0), 30, 10),  # a reflex vertex: the bisector must be flipped
    np.array([[0, 0], [3, 8], [0, 16], [12, 16], [12, 0]], float),  # a dent at (3, 8)
])
def test_inward_normals_are_unit_vectors_into_the_object(polygon):
    normals = normals_of(polygon)
    assert np.hypot(normals[:, 0], normals[:, 1]) == pytest.approx(np.ones(len(polygon)))
    assert np.all(points_in_polygon(polygon + 0.5 * normals, polygon))
    # In the other winding the "left" side is the outside: the normals flip with it.
    reversed_normals = normals_of(polygon[::-1])[::-1]
    assert reversed_normals == pytest.approx(-normals)


def test_balloon_signs_inside_outside_edge():
    offsets = window_offsets(3)
    normals = np.array([[1.0, 0.0]] * 3)  # the object lies towards +x
    energy = balloon_energy(offsets, normals, np.array([INSIDE, OUTSIDE, EDGE], np.int8))
    towards_object, away, tangent = offsets[:, 0] > 0, offsets[:, 0] < 0, offsets[:, 0] == 0
    # INSIDE: the object side +1 (high energy), the other side −1: pushed outward
    assert np.all(energy[0, towards_object] == 1) and np.all(energy[0, away] == -1)
    # OUTSIDE: the reverse: pulled in towards the object
    assert np.all(energy[1, towards_object] == -1) and np.all(energy[1, away] == 1)
    # EDGE: the same weight (0) everywhere; on the tangent line (staying among them) 0
    assert np.all(energy[2] == 0)
    assert np.all(energy[:, tangent] == 0) and energy[0, 0] == 0
    # the least balloon energy moves an INSIDE point outward, an OUTSIDE point inward
    assert offsets[np.argmin(energy[0])][0] < 0 and offsets[np.argmin(energy[1])][0] > 0


def test_balloon_follows_a_diagonal_normal():
    offsets = window_offsets(5)
    normal = np.array([[np.sqrt(0.5), np.sqrt(0.5)]])
    energy = balloon_energy(offsets, normal, np.array([INSIDE], np.int8))[0]
    side = offsets @ normal[0]
    assert np.all(energy[side > 0] == 1) and np.all(energy[side < 0] == -1)
    assert np.all(energy[np.isclose(side, 0)] == 0)


def test_classify_regions_by_the_share_of_object_pixels():
    fractions = np.array([1.0, 0.95, 0.9, 0.5, 0.1, 0.05, 0.0])
    regions = classify_regions(fractions, 0.9)
    assert list(regions) == [INSIDE, INSIDE, EDGE, EDGE, EDGE, OUTSIDE, OUTSIDE]
    assert (INSIDE, EDGE, OUTSIDE) == (1, 0, -1)


# --- normalisation --------------------------------------------------------------------------

def test_normalise_window_to_zero_one_with_a_floor():
    assert normalise_window(np.array([[0.0, 2.0, 4.0]]), 1.0)[0] == pytest.approx([0, 0.5, 1])
    assert normalise_window(np.array([[5.0, 9.0, 7.0]]), 1.0)[0] == pytest.approx([0, 1, 0.5])
    # a flat window (spread under the floor) is not stretched to the full range
    assert normalise_window(np.array([[3.0, 3.2, 3.1]]), 1.0)[0] == pytest.approx([0, 0.2, 0.1])
    assert normalise_window(np.array([[2.0, 2.0]]), 1.0)[0] == pytest.approx([0, 0])


def test_normalise_image_to_minus_one_zero_with_a_floor():
    # E_image = −g: the strongest edge gets −1, the weakest 0
    assert normalise_image(np.array([[0.0, 50.0, 100.0]]), 20.0)[0] == pytest.approx([0, -.5, -1])
    assert normalise_image(np.array([[10.0, 15.0]]), 20.0)[0] == pytest.approx([0, -0.25])


def test_normalisation_is_per_point_and_in_range():
    rng = np.random.default_rng(0)
    energy = rng.uniform(0, 4, (10, 25)) * rng.uniform(0, 1, (10, 1))
    window = normalise_window(energy, 0.5)
    image = normalise_image(energy * 100, 20.0)
    assert window.min() == 0 and window.max() <= 1
    assert np.all(window.min(axis=1) == 0)
    assert image.max() == 0 and image.min() >= -1
    wide = np.ptp(energy, axis=1) >= 0.5
    assert np.allclose(window[wide].max(axis=1), 1.0)


# --- the image term's edge strength ---------------------------------------------------------

def test_edge_strength_sees_an_edge_between_equally_bright_colours():
    """|∂x| + |∂y| per channel, the largest of the three: a red/green edge of equal grey
    level is as strong as its per-channel steps, where a grey-level gradient sees nothing."""
    image = np.zeros((20, 20, 3), np.uint8)
    image[:, :10] = (0, 100, 0)
    image[:, 10:] = (196, 0, 0)
    grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    assert abs(int(grey[0, 0]) - int(grey[0, 19])) <= 1
    edge = edge_strength(image)
    assert edge.shape == (20, 20) and edge.dtype == np.int16
    assert edge[10, 9] == edge[10, 10] == 4 * 196  # Sobel: 4 × the step, in the red channel
    assert edge[10, 3] == 0
    grey_edge = np.abs(cv2.Sobel(grey, cv2.CV_16S, 1, 0, ksize=3))
    assert grey_edge.max() <= 4
