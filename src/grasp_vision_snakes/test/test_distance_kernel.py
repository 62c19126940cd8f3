"""The compiled contact distance (distance_kernel) is the numpy reference's (grasp_common).

On random outlines at every distance, from crossing and nested to far apart, on few-point
outlines whose long edges pass the other's corner, on the tracker's parallel fingers; and
the backend's choice: compiled where the fit is, the reference for ``kernel: numpy``, without
numba and after a failed compilation (said once).
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from grasp_common.collision import outline_distance
from grasp_testing.synthetic_images import rectangle_outline
from grasp_vision_snakes.algorithm import greedy_backend
from grasp_vision_snakes.pipeline import TrackingPipeline

pytest.importorskip('numba', reason='numba is not installed: the compiled distance is not '
                    'tested (contacts are measured on numpy)')
from grasp_vision_snakes.algorithm import distance_kernel


def wobbly(rng: np.random.Generator, centre, radius: float, count: int) -> np.ndarray:
    angles = np.sort(rng.uniform(0, 2 * np.pi, count))
    radii = radius * (1 + 0.15 * rng.standard_normal(count).clip(-2, 2))
    return np.column_stack([centre[0] + radii * np.cos(angles),
                            centre[1] + radii * np.sin(angles)])


def assert_same_distance(a: np.ndarray, b: np.ndarray) -> float:
    expected = outline_distance(a, b)
    assert distance_kernel.compiled_outline_distance(a, b) == pytest.approx(expected, abs=1e-9)
    assert distance_kernel.compiled_outline_distance(b, a) == pytest.approx(expected, abs=1e-9)
    return expected


@pytest.mark.parametrize('seed', range(60))
def test_the_compiled_distance_is_the_reference_on_random_outlines(seed):
    rng = np.random.default_rng(seed)
    a = wobbly(rng, (0.0, 0.0), rng.uniform(5, 60), int(rng.integers(3, 150)))
    distances = []
    for shift in (rng.uniform(0, 150), rng.uniform(0, 10), 0.0):
        direction = rng.normal(size=2)
        centre = shift * direction / np.linalg.norm(direction)
        b = wobbly(rng, centre, rng.uniform(2, 60), int(rng.integers(3, 150)))
        distances.append(assert_same_distance(a, b))
    assert distances[-1] == 0.0  # the same centre: crossing or nested


@pytest.mark.parametrize('seed', range(100))
def test_the_compiled_distance_is_the_reference_on_long_edges(seed):
    rng = np.random.default_rng(5000 + seed)
    a = rng.uniform(0, 100, size=(int(rng.integers(3, 8)), 2))
    b = rng.uniform(0, 100, size=(int(rng.integers(3, 8)), 2)) + rng.uniform(-80, 80, size=2)
    assert_same_distance(a, b)


@pytest.mark.parametrize(('gap', 'expected'), [(370.0, 370.0), (3.0, 3.0), (0.0, 0.0),
                                               (-5.0, 0.0)])
def test_parallel_fingers_and_touching_ones(gap, expected):
    left = rectangle_outline(100, 150, 130, 310, 84)
    right = rectangle_outline(130 + gap, 150, 160 + gap, 310, 84)
    assert assert_same_distance(left, right) == pytest.approx(expected)
    inner = rectangle_outline(105, 160, 120, 300, 40)  # nested: no edge meets the other
    assert distance_kernel.compiled_outline_distance(left, inner) == 0.0


def test_the_contact_distance_follows_the_fits_kernel():
    assert greedy_backend.outline_distance_for('numpy') is outline_distance
    compiled = greedy_backend.outline_distance_for('auto')
    assert compiled is not outline_distance
    a, b = rectangle_outline(0, 0, 10, 40, 20), rectangle_outline(13, 0, 20, 40, 20)
    assert compiled(a, b) == pytest.approx(3.0)


def test_the_tracker_measures_the_same_contacts_on_both_kernels():
    from grasp_vision_snakes.algorithm.colour_model import HsvRange
    from grasp_vision_snakes.algorithm.tracker import ObjectSpec, TrackerParameters, with_greedy

    specs = [ObjectSpec(n, colour=HsvRange.from_list([0, 0, 0, 179, 255, 255]))
             for n in ('a', 'b')]
    monitors = {kernel: TrackingPipeline(specs, with_greedy(TrackerParameters(),
                                                           kernel=kernel), []).contact_monitor
                for kernel in ('numpy', 'auto')}
    assert monitors['numpy'].distance is outline_distance
    rng = np.random.default_rng(7)
    outlines = {'a': wobbly(rng, (50, 50), 20, 60), 'b': wobbly(rng, (95, 50), 20, 60)}
    measured = {kernel: monitor.add_frame(1, outlines)[0].contacts[0].distance
                for kernel, monitor in monitors.items()}
    assert measured['auto'] == pytest.approx(measured['numpy'], abs=1e-9)
    assert measured['numpy'] == pytest.approx(outline_distance(outlines['a'], outlines['b']))


def test_without_numba_contacts_are_measured_on_numpy(fresh_backend, without_numba):
    assert greedy_backend.outline_distance_for('auto') is outline_distance


def test_a_distance_kernel_that_fails_to_compile_falls_back_once(fresh_backend,
                                                                 monkeypatch, caplog):
    import numba.core.errors

    greedy_backend.choose('auto')  # the kernels imported
    calls = []

    def failing(a, b):
        calls.append(a)
        raise numba.core.errors.TypingError('Failed in nopython mode pipeline')

    monkeypatch.setattr(distance_kernel, 'compiled_outline_distance', failing)
    distance = greedy_backend.outline_distance_for('auto')
    a, b = rectangle_outline(0, 0, 10, 40, 20), rectangle_outline(14, 0, 20, 40, 20)
    with caplog.at_level(logging.WARNING, logger='grasp_vision_snakes.greedy'):
        assert distance(a, b) == pytest.approx(4.0)
        assert distance(a, b) == pytest.approx(4.0)
    assert len(calls) == 1  # tried once, then the reference
    assert len(caplog.records) == 1 and 'failed to compile (TypingError' in caplog.text
