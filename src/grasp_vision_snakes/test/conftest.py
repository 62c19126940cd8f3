"""Fixtures shared by the package's tests."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from grasp_vision_snakes.algorithm import greedy_backend


def _random_polygons(rng, count):
    """Half-pixel polygons, some with coincident or collinear points, some wholly on one
    point, every other one moved off the half-pixel grid."""
    for trial in range(count):
        points = np.round(rng.uniform(0, 20, (int(rng.integers(3, 30)), 2)) * 2) / 2
        if trial % 3 == 0:
            points[rng.integers(len(points))] = points[rng.integers(len(points))]  # coincident
        if trial % 5 == 0:
            points[1] = (points[0] + points[2]) / 2  # collinear neighbours
        if trial % 7 == 0:
            points[:] = points[0]  # all on one point
        if trial % 2:
            points = points + rng.uniform(-0.5, 0.5, points.shape)
        yield points


@pytest.fixture
def random_polygons():
    """``random_polygons(rng, count)``: degenerate-rich polygons for the fast-path tests."""
    return _random_polygons


@pytest.fixture
def fresh_backend(monkeypatch):
    """The backend as in a new process (numba not tried yet)."""
    state = greedy_backend._Compiled()
    monkeypatch.setattr(greedy_backend, '_COMPILED', state)
    return state


@pytest.fixture
def without_numba(monkeypatch):
    """numba as if it were not installed (the kernel's module not imported yet)."""
    monkeypatch.setitem(sys.modules, 'numba', None)
    monkeypatch.delitem(sys.modules, 'grasp_vision_snakes.algorithm.greedy_kernel')
    monkeypatch.delitem(sys.modules, 'grasp_vision_snakes.algorithm.distance_kernel',
                        raising=False)
