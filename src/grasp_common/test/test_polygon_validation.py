"""as_polygon refuses what cannot be a snake, and says how many points it was given."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_common.polygons import InvalidPolygonError, as_polygon


@pytest.mark.parametrize(('points', 'count'), [
    ([5.0, 7.0], 'got 1$'),  # one point, flat
    ([[5.0, 7.0]], 'got 1$'),  # one point, (N, 2)
    ([1.0, 2.0, 3.0, 4.0], 'got 2$'),
    ([5.0, 7.0, 5.0, 7.0, 5.0, 7.0], r'got 1 \(3 given, repeats dropped\)$'),
    ([0, 0, 1, 0, 1, 0, 0, 0], r'got 2 \(4 given, repeats dropped\)$'),
    ([], 'got 0$'),
])
def test_too_few_points_are_refused_with_the_real_count(points, count):
    with pytest.raises(InvalidPolygonError, match='needs at least 3 distinct points, ' + count):
        as_polygon(points)


def test_repeated_points_are_dropped_and_a_triangle_passes():
    polygon = as_polygon([0, 0, 0, 0, 4, 0, 0, 3, 0, 0])
    assert polygon.tolist() == [[4.0, 0.0], [0.0, 3.0], [0.0, 0.0]]  # the closing repeat too
    assert as_polygon(np.array([[0, 0], [4, 0], [0, 3]])).shape == (3, 2)
