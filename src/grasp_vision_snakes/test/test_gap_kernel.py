"""The compiled near-contact loops (gap_kernel) against the numpy references they replace."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_vision_snakes.algorithm import gap_fit, near_contact
from grasp_vision_snakes.algorithm.greedy_backend import near_contact_kernels_for, warm_up

pytest.importorskip('numba')
COMPILED = near_contact_kernels_for('numba')


def test_the_compiled_loops_are_chosen_where_the_fit_runs_on_numba():
    assert warm_up('numba').used == 'numba'
    assert near_contact_kernels_for('numpy') is near_contact.NUMPY_KERNELS
    assert near_contact_kernels_for('numba') is not near_contact.NUMPY_KERNELS


def test_outline_distances_match_the_reference():
    rng = np.random.default_rng(5)
    for _ in range(20):
        angle = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(5, 40)))
        radius = rng.uniform(5, 30)
        polygon = np.column_stack((radius * np.cos(angle), radius * np.sin(angle)))
        points = rng.uniform(-40, 40, (rng.integers(1, 30), 2))
        reference = near_contact.NUMPY_KERNELS.distances(points, polygon)
        compiled = COMPILED.distances(points, polygon)
        assert np.allclose(compiled, reference, rtol=0, atol=1e-9)


@pytest.mark.parametrize('sigma', [0.0, 0.37, 0.6, 1.2])
def test_grid_search_matches_the_reference(sigma):
    rng = np.random.default_rng(int(sigma * 100))
    count, length = 12, 14
    profiles = rng.uniform(0, 255, (count, length, 3))
    line_a = profiles + rng.normal(0, 5, profiles.shape)
    line_b = profiles + rng.normal(0, 5, profiles.shape)
    gap = rng.uniform(0, 80, (count, 3))
    a = 5.0 + rng.uniform(-1, 1, (count, 1)) + np.arange(-1.5, 1.51, 0.15)
    b = a + rng.uniform(0, 2, (count, 1))
    ra, rb, re = gap_fit.grid_best(profiles, line_a, line_b, gap, a, b, sigma)
    ca, cb, ce = COMPILED.search(profiles, line_a, line_b, gap, a, b, sigma)
    assert np.allclose(ce, re, rtol=1e-9)  # the least error, to rounding
    # where two candidates tie to rounding either may be chosen: their errors agree
    same = (ca == ra) & (cb == rb)
    assert same.mean() > 0.9


def test_a_fit_through_the_compiled_search_is_the_reference_fit():
    rng = np.random.default_rng(2)
    profiles = rng.uniform(20, 220, (6, 20, 3))
    start_a = np.full(6, 7.3)
    start_b = start_a + 1.2
    gap = np.tile([30.0, 32.0, 36.0], (6, 1))
    reference = gap_fit.fit_gaps(profiles, start_a, start_b, gap, 0.6)
    compiled = gap_fit.fit_gaps(profiles, start_a, start_b, gap, 0.6, COMPILED.search)
    assert np.allclose(compiled[2], reference[2], rtol=1e-9)
