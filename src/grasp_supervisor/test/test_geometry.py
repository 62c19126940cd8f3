"""Centroid, polygon distance and closing direction against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_common.collision import closest_points
from grasp_common.collision import outline_distance as polygon_distance
from grasp_common.polygons import as_polygon, centroid
from grasp_supervisor.geometry import direction_towards


def square(x0, y0, size=10.0):
    return np.array([[x0, y0], [x0 + size, y0], [x0 + size, y0 + size], [x0, y0 + size]])


def test_centroid_of_a_square_and_of_an_l_shape():
    assert np.allclose(centroid(square(0, 0)), [5.0, 5.0])
    # L of two unit-area-weighted parts: [0,2]x[0,1] (area 2) and [0,1]x[1,2] (area 1)
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
    expected = (2 * np.array([1.0, 0.5]) + 1 * np.array([0.5, 1.5])) / 3
    assert np.allclose(centroid(ell), expected)
    # winding does not matter
    assert np.allclose(centroid(ell[::-1]), expected)


def test_centroid_of_a_degenerate_polygon_is_the_vertex_mean():
    line = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    assert np.allclose(centroid(line), [2.0, 0.0])


@pytest.mark.parametrize(
    ('b', 'expected'),
    [
        (square(20, 0), 10.0),  # side by side, 10 px apart
        (square(13, 14), 5.0),  # corner to corner: 3-4-5
        (square(10, 0), 0.0),  # sharing an edge
        (square(5, 5), 0.0),  # overlapping
        (square(2, 2, 4), 0.0),  # inside
    ],
)
def test_polygon_distance(b, expected):
    a = square(0, 0)
    assert polygon_distance(a, b) == pytest.approx(expected)
    assert polygon_distance(b, a) == pytest.approx(expected)


def test_crossing_polygons_without_vertices_inside_have_distance_zero():
    tall = np.array([[4, -10], [6, -10], [6, 20], [4, 20]], dtype=float)
    wide = np.array([[-10, 4], [20, 4], [20, 6], [-10, 6]], dtype=float)
    assert polygon_distance(tall, wide) == 0.0


def test_closest_points_and_direction():
    a, b = square(0, 0), square(0, -30)  # b is 20 px above a (y down)
    distance, on_a, on_b = closest_points(a, b)
    assert distance == pytest.approx(20.0)
    assert on_a[1] == pytest.approx(0.0) and on_b[1] == pytest.approx(-20.0)
    assert np.allclose(direction_towards(a, b), [0.0, -1.0])


def test_direction_when_touching_falls_back_to_centroids():
    a, b = square(0, 0), square(10, 0)
    assert np.allclose(direction_towards(a, b), [1.0, 0.0])


@pytest.mark.parametrize('bad', [[[0, 0], [1, 1]], [[0, 0, 0]], [[0, 0], [1, np.nan], [2, 0]]])
def test_as_polygon_rejects_bad_input(bad):
    with pytest.raises(ValueError, match='polygon'):
        as_polygon(bad)
