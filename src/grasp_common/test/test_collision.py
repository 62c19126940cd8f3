"""Collision distance between two snakes (paper, section IV-B) on hand-built geometry."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_common.collision import outline_distance, point_to_segment_distances, polygons_overlap
from grasp_common.polygons import object_on_left


def disc_outline(centre, radius: float, count: int) -> np.ndarray:
    """``count`` points on a circle, in the winding of grasp_common.polygons."""
    angle = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    circle = np.column_stack([np.cos(angle), np.sin(angle)]) * radius + np.asarray(centre)
    return object_on_left(circle)


def box(x0, y0, x1, y1):
    return object_on_left(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float))


A = box(0, 0, 10, 10)


@pytest.mark.parametrize(('b', 'expected'), [
    (box(10, 0, 20, 10), 0.0),  # touching along a side
    (box(10, 10, 20, 20), 0.0),  # touching at a corner
    (box(5, 5, 15, 15), 0.0),  # overlapping
    (box(2, 2, 8, 8), 0.0),  # inside
    (box(-5, -5, 15, 15), 0.0),  # around
    (box(-5, 3, 15, 7), 0.0),  # crossing, no vertex of either inside the other
    (box(13, 0, 20, 10), 3.0),  # parallel sides 3 px apart
    (box(12.5, -20, 20, 30), 2.5),  # parallel, the nearest points are interior to both sides
    (box(13, 14, 20, 20), 5.0),  # corner to corner, a 3-4-5 triangle
])
def test_snake_distance(b, expected):
    assert outline_distance(A, b) == pytest.approx(expected)
    assert outline_distance(b, A) == pytest.approx(expected)  # symmetric


def test_point_on_a_segment_is_at_distance_zero():
    # the paper's figure 9: a point of the finger snake lies on a segment of the block snake
    triangle = object_on_left(np.array([[5, 10], [0, 20], [10, 20]], float))
    assert outline_distance(A, triangle) == 0.0
    assert outline_distance(triangle, A) == 0.0


def test_a_vertex_nearest_a_segment_interior_uses_point_to_segment():
    # The tip (5, 13) is 3 px below the middle of A's bottom side; the nearest vertices of A
    # are √34 ≈ 5.83 px away, the nearest other vertices further still.
    wedge = object_on_left(np.array([[5, 13], [-5, 30], [15, 30]], float))
    assert outline_distance(A, wedge) == pytest.approx(3.0)  # segment to point
    assert outline_distance(wedge, A) == pytest.approx(3.0)  # point to segment
    vertex_to_vertex = np.linalg.norm(A[:, None] - wedge[None], axis=2).min()
    assert vertex_to_vertex == pytest.approx(np.sqrt(34))


def test_segment_to_point_and_point_to_segment_are_the_two_directions():
    wedge = object_on_left(np.array([[5, 13], [-5, 30], [15, 30]], float))
    assert point_to_segment_distances(wedge, A).min() == pytest.approx(3.0)
    assert point_to_segment_distances(A, wedge).min() > 3.0  # A's corners to the wedge


def test_point_to_segment_distances_hand_values():
    segment_square = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    points = np.array([[5, -2], [-3, -4], [12, 5], [5, 5]], float)
    distances = point_to_segment_distances(points, segment_square)
    assert distances.shape == (4, 4)
    assert distances[0, 0] == pytest.approx(2.0)  # beside the interior of segment 0
    assert distances[1, 0] == pytest.approx(5.0)  # beyond its end: to the endpoint (0, 0)
    assert distances[2, 1] == pytest.approx(2.0)
    assert distances[3] == pytest.approx([5.0, 5.0, 5.0, 5.0])


def test_distance_is_symmetric_on_random_convex_snakes():
    rng = np.random.default_rng(11)
    for _ in range(30):
        a = disc_outline(rng.uniform(0, 50, 2), rng.uniform(3, 10), int(rng.integers(5, 20)))
        b = disc_outline(rng.uniform(0, 50, 2), rng.uniform(3, 10), int(rng.integers(5, 20)))
        assert outline_distance(a, b) == pytest.approx(outline_distance(b, a))
        if not polygons_overlap(a, b):
            # the brute-force definition: the minimum over both point-to-segment sets
            brute = min(point_to_segment_distances(a, b).min(),
                        point_to_segment_distances(b, a).min())
            assert outline_distance(a, b) == pytest.approx(brute)
            assert outline_distance(a, b) > 0


def test_distance_of_two_discs_matches_geometry():
    a = disc_outline((0, 0), 10, 360)
    b = disc_outline((30, 0), 10, 360)
    assert outline_distance(a, b) == pytest.approx(10.0, abs=1e-9)  # vertices at (±10, 0)


def test_polygons_overlap():
    assert polygons_overlap(A, box(2, 2, 8, 8)) and polygons_overlap(box(2, 2, 8, 8), A)
    assert polygons_overlap(A, box(10, 0, 20, 10))
    assert not polygons_overlap(A, box(11, 0, 20, 10))


def brute_force_distance(a, b):
    """The paper's three sets of distances in full (and 0 for overlapping snakes)."""
    if polygons_overlap(a, b):
        return 0.0
    point_to_point = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2).min()
    return float(min(point_to_point, point_to_segment_distances(a, b).min(),
                     point_to_segment_distances(b, a).min()))


@pytest.mark.parametrize('seed', range(40))
def test_the_pruned_distance_is_the_brute_force_one(seed):
    # Wobbly outlines of 10 to 150 points at every distance, from overlapping to far apart,
    # some nested: the pruning must never change the answer.
    rng = np.random.default_rng(seed)

    def wobbly(centre, radius, count):
        angles = np.sort(rng.uniform(0, 2 * np.pi, count))
        radii = radius * (1 + 0.15 * rng.standard_normal(count).clip(-2, 2))
        return np.column_stack([centre[0] + radii * np.cos(angles),
                                centre[1] + radii * np.sin(angles)])

    a = wobbly((0.0, 0.0), rng.uniform(5, 60), int(rng.integers(10, 150)))
    for shift in (rng.uniform(0, 150), rng.uniform(0, 10), 0.0):
        direction = rng.normal(size=2)
        centre = shift * direction / np.linalg.norm(direction)
        b = wobbly(centre, rng.uniform(2, 60), int(rng.integers(10, 150)))
        assert outline_distance(a, b) == pytest.approx(brute_force_distance(a, b), abs=1e-9)


@pytest.mark.parametrize('seed', range(200))
def test_long_edges_past_a_box_corner_are_not_pruned(seed):
    # A few points and long edges: an edge can pass the other outline's bounding box nearer
    # than both its ends, which the box pruning must allow for.
    rng = np.random.default_rng(1000 + seed)
    a = rng.uniform(0, 100, size=(int(rng.integers(3, 8)), 2))
    b = rng.uniform(0, 100, size=(int(rng.integers(3, 8)), 2)) + rng.uniform(-80, 80, size=2)
    assert outline_distance(a, b) == pytest.approx(brute_force_distance(a, b), abs=1e-9)
    assert outline_distance(b, a) == pytest.approx(outline_distance(a, b), abs=1e-9)


def test_an_edge_crossing_the_corner_of_the_other_box_is_measured():
    # b's long edge (−30, 25) → (25, −30) passes a's corner (0, 0) at 5/√2 px, while both
    # its ends are 30 px from a's box, farther than b's third point is from (0, 0) (20.5 px).
    a = np.array([[0.0, 0.0], [0.0, 50.0], [50.0, 50.0], [50.0, 0.0]])
    b = np.array([[-30.0, 25.0], [25.0, -30.0], [-14.5, -14.5]])
    expected = 5.0 / np.sqrt(2.0)
    assert outline_distance(a, b) == pytest.approx(expected)
    assert outline_distance(a, b) == pytest.approx(brute_force_distance(a, b))
