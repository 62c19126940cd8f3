"""The compiled greedy fit (greedy_kernel) fits what the numpy reference (greedy) fits.

The same snakes, iterations, points moved and energies, to the bit, on the simulator's frames
tracked frame to frame (three objects, both appearances, the histogram objects' iteration
caps), on random perturbed snakes (at and past the image border, dense enough that the
validation pass reverts and repairs moves), with corner relaxation on and off, other
windows and weights, and explicit per-snake caps; and one greedy step and one validation
pass on their own. The kernel compiles once per test session (numba's on-disk cache makes
that a fraction of a second after the first build).
"""

from __future__ import annotations

from dataclasses import replace
import logging

import numpy as np
import pytest

from fma_sim_camera.world import World
from grasp_testing.synthetic_images import draw_l_shape, ellipse_outline
from grasp_vision_snakes.algorithm import greedy, greedy_backend
from grasp_vision_snakes.algorithm import tracker as tracker_module
from grasp_vision_snakes.algorithm.colour_model import HsvRange, learn_hsv_range
from grasp_vision_snakes.algorithm.energies import window_offsets
from grasp_vision_snakes.algorithm.features import Region, compute_feature_maps
from grasp_vision_snakes.algorithm.greedy import GreedyParameters, SnakeBatch, StepResult
from grasp_vision_snakes.algorithm.tracker import (
    ObjectSpec,
    SnakeTracker,
    TrackerParameters,
    with_greedy,
)

pytest.importorskip('numba', reason='numba is not installed: the compiled greedy fit is not '
                    'tested (the tracker fits on numpy)')
from grasp_vision_snakes.algorithm import greedy_kernel

SIZE = (160, 120)
VARIANTS = {
    'paper': GreedyParameters(),
    'no-corners': GreedyParameters(corner_relaxation=False),
    'many-corners': GreedyParameters(corner_curvature=0.2, corner_edge=10.0),
    'window3': GreedyParameters(window=3, min_energy_gain=0.0),
    'window7-weights': GreedyParameters(window=7, alpha=0.3, beta=2.0, gamma=0.5, delta=1.5,
                                        min_energy_gain=0.0, continuity_floor=1e-6,
                                        curvature_floor=1e-6, image_floor=1e-6),
    'strict-validation': GreedyParameters(min_spacing=2.0, max_turn_degrees=100.0),
    'no-balloon': GreedyParameters(delta=0.0),
    # 14/25 and 11/25 of a 5 × 5 window: fractions equal to the thresholds in float32 (not
    # in float64: float32(0.56) > 0.56, float32(1 − 0.56) < 1 − 0.56)
    'threshold-0.56': GreedyParameters(balloon_threshold=0.56),
}


def assert_same_fit(compiled: greedy.FitResult, reference: greedy.FitResult) -> None:
    assert len(compiled.snakes) == len(reference.snakes)
    for ours, theirs in zip(compiled.snakes, reference.snakes, strict=True):
        assert np.array_equal(ours, theirs)
    assert compiled.iterations.tolist() == reference.iterations.tolist()
    assert compiled.points_moved.tolist() == reference.points_moved.tolist()
    assert np.array_equal(compiled.energy, reference.energy)  # to the bit


def fit_both(snakes, maps, params, image_size, caps=None):
    reference = greedy.fit_snakes(snakes, maps, params, image_size, caps)
    compiled = greedy_kernel.fit_snakes(snakes, maps, params, image_size, caps)
    assert_same_fit(compiled, reference)
    return reference


@pytest.fixture
def reverts(monkeypatch):
    """Counts the validation rounds of the numpy reference that found offending moves."""
    found = {'rounds': 0}
    original = greedy._offending_moves

    def counting(*args, **kwargs):
        offending = original(*args, **kwargs)
        found['rounds'] += bool(offending.any())
        return offending

    monkeypatch.setattr(greedy, '_offending_moves', counting)
    return found


# --- the simulator's scenes, tracked frame to frame -----------------------------------------

def scripted_frames(name: str, seed: int, count: int):
    """``count`` frames of scenario ``name`` at 640×480: the fingers close fast (so the
    snakes have far to go each frame) and the arm lifts."""
    world = World.from_scenario(name, seed, image_size=(640, 480))
    chambers = [f'{f.name}_a' for f in world.scenario.fingers]
    frame = world.frame()
    yield world, frame
    for index in range(1, count):
        pressure = min(index * 6e3, 90e3)
        frame = world.step(1 / 30, dict.fromkeys(chambers, pressure),
                           0.03 if index > count // 2 else 0.0)
        yield world, frame


def record_fits(monkeypatch) -> list:
    """Every fit the tracker asks for, with the numpy reference's result (which it tracks
    with)."""
    calls = []

    def recording(snakes, maps, params, image_size, caps=None):
        result = greedy.fit_snakes(snakes, maps, params, image_size, caps)
        calls.append(([s.copy() for s in snakes], maps, params, image_size, caps, result))
        return result

    monkeypatch.setattr(tracker_module, 'fit_snakes', recording)
    return calls


@pytest.mark.parametrize('name, seed', [('grasp_extract', 0), ('touch', 0), ('slip', 3)])
@pytest.mark.parametrize('mode', ['hsv_box', 'mixed'])
def test_the_kernel_fits_the_simulators_frames_as_numpy_does(name, seed, mode, monkeypatch):
    calls = record_fits(monkeypatch)
    tracker = None
    for world, frame in scripted_frames(name, seed, 18):
        if tracker is None:
            ranges = world.scenario.color_ranges()
            # mixed: the fingers by their outline (histograms, capped iterations once
            # settled), the objects by colour: caps that differ within one batch.
            specs = [ObjectSpec(n, polygon=frame.truth[n]) if mode == 'mixed'
                     and n.startswith('finger') else
                     ObjectSpec(n, colour=HsvRange.from_list(ranges[n]), appearance='hsv_box')
                     for n in world.tracked_names]
            tracker = SnakeTracker(specs, TrackerParameters(settling_frames=3))
        tracker.process(frame.image)
    assert len(calls) == 18
    capped = 0
    assert max(len(snakes) for snakes, *_ in calls) == len(world.tracked_names)
    for snakes, maps, params, image_size, caps, reference in calls:
        compiled = greedy_kernel.fit_snakes(snakes, maps, params, image_size, caps)
        assert_same_fit(compiled, reference)
        capped += caps is not None and min(caps) < max(caps)
    assert (capped > 0) == (mode == 'mixed')
    assert sum(int(r.points_moved.sum()) for *_, r in calls) > 100  # the snakes do work


# --- random snakes on a synthetic frame -----------------------------------------------------

def random_scene(rng: np.random.Generator):
    """A noisy L and 1–4 perturbed elliptic snakes, some off it, some past the image border,
    some dense (short segments: clashes for the validation pass), on whole, half or odd
    pixels."""
    corner = rng.uniform((10, 5), (60, 40))
    frame, _ = draw_l_shape(corner, 70, 26, (200, 40, 40), size=SIZE,
                            noise_sigma=float(rng.uniform(2, 14)), seed=int(rng.integers(1000)))
    snakes = []
    for _ in range(int(rng.integers(1, 5))):
        centre = rng.uniform((-5, -5), (SIZE[0] + 5, SIZE[1] + 5))
        axes = rng.uniform(5, 30, 2)
        spacing = rng.choice([1.5, 3.0, 8.0])
        count = int(np.clip(np.pi * axes.sum() / spacing, 5, 90))
        snake = ellipse_outline(centre, axes, rng.uniform(0, 180), count)
        snake = snake + rng.normal(0, rng.uniform(0, 2), snake.shape)
        grid = rng.choice([1, 2, 0])  # whole, half pixels, or as they are
        snake = np.round(snake * grid) / grid if grid else snake
        if greedy.winding_of(snake, SnakeBatch.of([snake]))[0] > 0:
            snake = snake[::-1].copy()
        snakes.append(snake)
    inside = ellipse_outline(corner + np.array((13, 40)), (8, 25), 0, 12)  # the L's bar
    colour = learn_hsv_range(frame, np.round(inside))
    return frame, snakes, colour


@pytest.mark.parametrize('variant', list(VARIANTS))
def test_the_kernel_fits_random_snakes_as_numpy_does(variant, reverts):
    params = VARIANTS[variant]
    rng = np.random.default_rng(sorted(VARIANTS).index(variant))
    iterations = 0
    for _ in range(15):
        frame, snakes, colour = random_scene(rng)
        margin = int(rng.choice([3, 24]))  # small regions: the pixels get clamped
        regions = [Region.around(s, margin, frame.shape) for s in snakes]
        maps = compute_feature_maps(frame, regions, [colour] * len(snakes), params.window)
        iterations += int(fit_both(snakes, maps, params, SIZE).iterations.sum())
    assert iterations > 250
    assert reverts['rounds'] > 100  # the validation pass did set moves back


@pytest.mark.parametrize('caps', [[2, 20, 0], [5, 5, 5], [0, 0, 0], [1, 7, 30]])
def test_per_snake_caps_stop_the_same_snakes(caps):
    rng = np.random.default_rng(5)
    frame, _, colour = random_scene(rng)
    snakes = [np.round(ellipse_outline(c, (14, 20), 10, 14)) for c in ((40, 60), (90, 50),
                                                                      (140, 100))]
    regions = [Region.around(s, 24, frame.shape) for s in snakes]
    maps = compute_feature_maps(frame, regions, [colour] * 3, 5)
    for params in (GreedyParameters(), GreedyParameters(max_iterations=4)):
        fit_both(snakes, maps, params, SIZE, caps)


def test_a_fit_of_no_iterations_moves_nothing():
    frame, snakes, colour = random_scene(np.random.default_rng(8))
    maps = compute_feature_maps(frame, [Region.around(s, 24, frame.shape) for s in snakes],
                                [colour] * len(snakes), 5)
    result = fit_both(snakes, maps, GreedyParameters(max_iterations=0), SIZE)
    assert result.iterations.sum() == 0 and not result.energy.any()


def test_the_tracker_runs_the_same_on_both_kernels():
    frames = [draw_l_shape((35 + 3 * k, 20 + k), 70, 26, (200, 40, 40), size=SIZE,
                           noise_sigma=10.0, seed=k)[0] for k in range(12)]
    start = np.array([[40, 30], [56, 30], [56, 86], [100, 86], [100, 90], [40, 90]], float)
    runs = {}
    for kernel in ('numpy', 'numba'):
        params = with_greedy(TrackerParameters(), kernel=kernel)
        tracker = SnakeTracker([ObjectSpec('L', polygon=start, appearance='hsv_box'),
                                ObjectSpec('L2', polygon=start + np.array((20, 10)))],
                               params)
        runs[kernel] = [tracker.process(frame) for frame in frames]
    for numpy_frame, numba_frame in zip(runs['numpy'], runs['numba'], strict=True):
        for a, b in zip(numpy_frame, numba_frame, strict=True):
            assert np.array_equal(a.polygon, b.polygon)
            assert (a.iterations, a.points_moved, a.energy) == \
                (b.iterations, b.points_moved, b.energy)


# --- one step, one validation pass ----------------------------------------------------------

@pytest.mark.parametrize('variant', list(VARIANTS))
def test_one_greedy_step_has_the_reference_energies(variant):
    params = VARIANTS[variant]
    rng = np.random.default_rng(100 + sorted(VARIANTS).index(variant))
    for _ in range(10):
        frame, snakes, colour = random_scene(rng)
        maps = compute_feature_maps(frame, [Region.around(s, 6, frame.shape) for s in snakes],
                                    [colour] * len(snakes), params.window)
        batch, points = SnakeBatch.of(snakes), np.concatenate(snakes)
        offsets = window_offsets(params.window)
        reference = greedy.greedy_step(points, batch, maps, params, offsets, SIZE)
        compiled = greedy_kernel.greedy_step(points, batch, maps, params, offsets, SIZE)
        assert np.array_equal(compiled.candidates, reference.candidates)
        assert np.array_equal(compiled.energies, reference.energies)  # to the bit
        assert np.array_equal(compiled.proposed, reference.proposed)


def test_one_validation_pass_keeps_the_reference_moves():
    """Random proposals (any candidates, any energies) on valid snakes of every size,
    including 3 and 4 points, where a point's neighbours' neighbours are its neighbours."""
    rng = np.random.default_rng(2024)
    offending = 0
    for trial in range(400):
        snakes = []
        for _ in range(int(rng.integers(1, 4))):
            radius = rng.uniform(2, 12)
            snake = ellipse_outline(rng.uniform(10, 70, 2), (radius, radius * rng.uniform(0.3, 1)),
                                    rng.uniform(0, 180), int(rng.integers(3, 18)))
            snakes.append(np.round(snake * 2) / 2)
        old = np.concatenate(snakes)
        count = int(rng.integers(2, 12))
        offsets = rng.integers(-4, 5, (len(old), count, 2)).astype(float)
        offsets[:, 0] = 0.0  # candidate 0 is staying, as in greedy_step
        candidates = old[:, None] + offsets
        energies = rng.normal(0, 1, (len(old), count))
        energies[:, 0] = 0.0
        energies[:, 1:][rng.random((len(old), count - 1)) < 0.2] = -0.5  # ties
        proposed = candidates[np.arange(len(old)), np.argmin(energies, axis=1)]
        step = StepResult(candidates, energies, proposed)
        batch = SnakeBatch.of(snakes)
        spacing, turn = ((0.5, 120.0), (2.0, 100.0))[trial % 2]
        reference = greedy.keep_valid_moves(old, step, batch, spacing, turn)
        compiled = greedy_kernel.keep_valid_moves(old, step, batch, spacing, turn)
        assert np.array_equal(compiled, reference)
        offending += int((reference != proposed).any())
    assert offending > 100


def test_half_pixels_round_to_even_and_points_past_the_border_clamp():
    frame, _ = draw_l_shape((35, 20), 70, 26, (200, 40, 40), size=SIZE, noise_sigma=8.0)
    snakes = [ellipse_outline((50, 60), (12, 30), 10, 19) + 0.5,  # x.5: rint to even
              ellipse_outline((150, 100), (15, 12), 0, 11),  # past the right and bottom
              ellipse_outline((-3, 4), (10, 10), 0, 9)]  # past the left and top
    colour = learn_hsv_range(frame, np.round(snakes[0]))
    for margin in (2, 24):
        maps = compute_feature_maps(frame, [Region.around(s, margin, frame.shape)
                                            for s in snakes], [colour] * 3, 5)
        fit_both(snakes, maps, GreedyParameters(), SIZE)


# --- choosing the implementation ------------------------------------------------------------

def test_auto_and_numba_choose_the_kernel_and_numpy_the_reference():
    assert greedy_backend.choose('auto').used == 'numba'
    assert greedy_backend.choose('numba').used == 'numba'
    numpy = greedy_backend.choose('numpy')
    assert numpy.used == 'numpy' and not numpy.fell_back
    assert greedy_backend.warm_up('auto').used == 'numba'
    with pytest.raises(ValueError, match='kernel must be one of'):
        greedy_backend.choose('fortran')
    with pytest.raises(ValueError, match='kernel must be one of'):
        GreedyParameters(kernel='fortran')


def _fit_twice(kernel: str):
    frame, snakes, colour = random_scene(np.random.default_rng(3))
    maps = compute_feature_maps(frame, [Region.around(s, 24, frame.shape) for s in snakes],
                                [colour] * len(snakes), 5)
    params = GreedyParameters(kernel=kernel)
    reference = greedy.fit_snakes(snakes, maps, params, SIZE)
    for _ in range(2):
        assert_same_fit(greedy_backend.fit_snakes(snakes, maps, params, SIZE), reference)


def test_without_numba_the_fit_runs_on_numpy_and_says_so_once(fresh_backend, without_numba,
                                                               caplog):
    with caplog.at_level(logging.WARNING, logger='grasp_vision_snakes.greedy'):
        _fit_twice('auto')
        _fit_twice('numba')
    assert len(caplog.records) == 1
    assert 'greedy fit: numpy, not numba' in caplog.text
    assert "numba is not importable (ModuleNotFoundError: import of numba halted" in caplog.text
    choice = greedy_backend.warm_up('auto')
    assert choice.used == 'numpy' and choice.fell_back and 'not importable' in choice.reason


def test_a_kernel_that_fails_to_compile_falls_back_to_numpy_once(fresh_backend, monkeypatch,
                                                                 caplog):
    import numba.core.errors

    calls = []

    def failing(*args, **kwargs):
        calls.append(args)
        raise numba.core.errors.TypingError('Failed in nopython mode pipeline')

    monkeypatch.setattr(greedy_kernel, 'fit_snakes', failing)
    with caplog.at_level(logging.WARNING, logger='grasp_vision_snakes.greedy'):
        _fit_twice('auto')
    assert len(calls) == 1  # tried once, then numpy for the rest of the process
    assert len(caplog.records) == 1 and 'failed to compile (TypingError' in caplog.text
    assert greedy_backend.choose('numba').used == 'numpy'


def test_after_a_warm_up_that_fell_back_the_fit_says_nothing_more(fresh_backend,
                                                                  without_numba, caplog):
    assert greedy_backend.warm_up('numba').fell_back  # the caller reports it
    with caplog.at_level(logging.WARNING, logger='grasp_vision_snakes.greedy'):
        _fit_twice('numba')
    assert not caplog.records


def test_the_kernel_parameter_reaches_the_fit():
    from grasp_vision_snakes.parameters import tracker_parameters

    assert tracker_parameters({'kernel': 'numpy'}).greedy.kernel == 'numpy'
    assert TrackerParameters().greedy.kernel == 'auto'
    with pytest.raises(ValueError, match='kernel must be one of auto, numba, numpy'):
        tracker_parameters({'kernel': 'gpu'})
    assert replace(GreedyParameters(), kernel='numba').kernel == 'numba'
