"""The validation pass of the greedy fit: no self-intersection, no coincident neighbours.

The paper: "Once all the points were evaluated, we made one trip around the snake making sure
that the new positions of snake control points were valid (non-overlapping)."
"""

from __future__ import annotations

import numpy as np
import pytest

from grasp_common.polygons import signed_area
from grasp_testing.synthetic_images import disc_outline, draw_l_shape, ellipse_outline
from grasp_vision_snakes.algorithm import tracker as tracker_module
from grasp_vision_snakes.algorithm.colour_model import learn_hsv_range
from grasp_vision_snakes.algorithm.features import Region, compute_feature_maps
from grasp_vision_snakes.algorithm.geometry import (
    resample,
    segment_lengths,
    self_intersecting_segments,
    turn_cosine,
)
from grasp_vision_snakes.algorithm.greedy import (
    GreedyParameters,
    SnakeBatch,
    StepResult,
    fit_snakes,
    keep_valid_moves,
)
from grasp_vision_snakes.algorithm.tracker import ObjectSpec, SnakeTracker, TrackerParameters

MIN_SPACING = 0.5
MAX_TURN = 120.0


def problems(snake: np.ndarray, before: np.ndarray | None = None) -> list[str]:
    """What is wrong with a snake in the tracker's winding (empty when it is valid)."""
    found = []
    if self_intersecting_segments(snake).any():
        found.append('self-intersecting')
    if segment_lengths(snake).min() < MIN_SPACING:
        found.append('coincident neighbours')
    if signed_area(snake) >= 0:
        found.append('winding flipped')
    turns = turn_cosine(snake - np.roll(snake, 1, axis=0), np.roll(snake, -1, axis=0) - snake)
    if (turns < np.cos(np.radians(MAX_TURN)) - 1e-9).any():
        found.append('folded')
    return found


def step_to(old: np.ndarray, targets: dict[int, tuple[float, float]]) -> StepResult:
    """A step whose only candidates are staying (energy 0) and the target (energy −1)."""
    candidates = np.repeat(old[:, None], 2, axis=1)
    energies = np.zeros((len(old), 2))
    for index, target in targets.items():
        candidates[index, 1] = target
        energies[index, 1] = -1.0
    proposed = candidates[np.arange(len(old)), np.argmin(energies, axis=1)]
    return StepResult(candidates, energies, proposed)


def validate(old, targets):
    return keep_valid_moves(old, step_to(old, targets), SnakeBatch.of([old]), MIN_SPACING,
                            MAX_TURN)


# A tall hexagon in the tracker's winding (down the left side, back up the right one).
TALL = np.array([[0, 0], [0, 30], [0, 60], [20, 60], [20, 30], [20, 0]], float)


def test_a_valid_move_is_kept():
    new = validate(TALL, {1: (5, 30)})
    assert tuple(new[1]) == (5.0, 30.0)
    assert not problems(new)


def test_a_move_that_makes_the_snake_cross_itself_is_refused():
    new = validate(TALL, {1: (25, 30)})  # through the right side
    assert np.array_equal(new, TALL)


def test_a_move_onto_a_neighbour_is_refused():
    new = validate(TALL, {1: (0, 60)})
    assert np.array_equal(new, TALL)
    new = validate(TALL, {1: (0, 59.8)})  # closer than min_spacing
    assert np.array_equal(new, TALL)


def test_a_move_that_folds_the_contour_back_is_refused():
    # (0, 30) → (19, 31): no crossing, but the contour turns back by more than 120° at both
    # neighbours, (0, 0) and (0, 60)
    new = validate(TALL, {1: (19, 31)})
    assert np.array_equal(new, TALL)


def test_of_two_moves_that_clash_one_is_kept():
    # Each move alone dents one side; together the dents cross each other.
    alone_1, alone_4 = validate(TALL, {1: (12, 30)}), validate(TALL, {4: (8, 30)})
    assert tuple(alone_1[1]) == (12, 30) and tuple(alone_4[4]) == (8, 30)
    both = validate(TALL, {1: (12, 30), 4: (8, 30)})
    assert not problems(both)
    moved = np.flatnonzero(np.any(both != TALL, axis=1))
    assert len(moved) == 1 and moved[0] in (1, 4)


def test_random_proposals_never_leave_an_invalid_snake():
    rng = np.random.default_rng(2024)
    checked = 0
    for _ in range(200):
        snakes = []
        for _ in range(int(rng.integers(1, 3))):
            radius = rng.uniform(3, 9)
            snake = ellipse_outline(rng.uniform(20, 60, 2), (radius, radius * rng.uniform(0.4, 1)),
                                    rng.uniform(0, 180), int(rng.integers(5, 14)))
            snake = np.round(snake * 2) / 2  # half-pixel positions, as after a few moves
            if not problems(snake):
                snakes.append(snake)
        if not snakes:
            continue
        old = np.concatenate(snakes)
        count = 6
        offsets = rng.integers(-4, 5, (len(old), count, 2)).astype(float)
        offsets[:, 0] = 0.0  # candidate 0 is staying, as in greedy_step
        candidates = old[:, None] + offsets
        energies = rng.normal(0, 1, (len(old), count))
        energies[:, 0] = 0.0
        proposed = candidates[np.arange(len(old)), np.argmin(energies, axis=1)]
        batch = SnakeBatch.of(snakes)
        new = keep_valid_moves(old, StepResult(candidates, energies, proposed), batch,
                               MIN_SPACING, MAX_TURN)
        for snake in batch.split(new):
            assert not problems(snake)
            checked += 1
    assert checked > 150


# --- whole fits over a noisy sequence -------------------------------------------------------

def triangle_wave(k: int, period: int, amplitude: float) -> float:
    phase = k % (2 * period)
    return amplitude * (phase if phase <= period else 2 * period - phase) / period


def moving_l_frames(count=30, noise=12.0):
    """An L moving 3 px a frame right and back, and down and up: (frame, outline) pairs."""
    for k in range(count):
        corner = (35 + triangle_wave(k, 12, 36), 20 + triangle_wave(k, 5, 5))
        yield draw_l_shape(corner, 70, 26, (200, 40, 40), size=(160, 120), noise_sigma=noise,
                           seed=k)


START_L = np.array([[40, 30], [56, 30], [56, 86], [100, 86], [100, 90], [40, 90]], float)


@pytest.mark.parametrize('params', [
    TrackerParameters(),
    TrackerParameters(min_segment_px=1.5, max_segment_px=4.0),  # dense: more clashes
    TrackerParameters(motion_prediction=False),
], ids=['default', 'dense', 'no-prediction'])
@pytest.mark.parametrize('appearance', ['hsv_box', 'histogram'])
def test_no_fit_produces_an_invalid_snake_on_a_noisy_moving_l(params, appearance, monkeypatch):
    fits = []

    def recording_fit(snakes, maps, greedy, image_size, caps=None):
        result = fit_snakes(snakes, maps, greedy, image_size, caps)
        fits.append((snakes, result.snakes))
        return result

    monkeypatch.setattr(tracker_module, 'fit_snakes', recording_fit)
    tracker = SnakeTracker([ObjectSpec('L', appearance=appearance, polygon=START_L)], params)
    tracked = 0
    for frame, _ in moving_l_frames():
        result = tracker.process(frame)[0]
        tracked += result.polygon is not None
    assert tracked >= 20 and len(fits) >= 20
    checked = 0
    for starts, results in fits:
        for start, snake in zip(starts, results, strict=True):
            assert len(snake) == len(start)
            if not problems(start):  # keep_valid_moves' precondition: old is valid
                assert not problems(snake), problems(snake)
                checked += 1
    assert checked >= 0.8 * len(fits)


@pytest.mark.parametrize('appearance', ['hsv_box', 'histogram'])
def test_tracker_output_is_valid_on_a_noisy_moving_l(appearance):
    tracker = SnakeTracker([ObjectSpec('L', appearance=appearance, polygon=START_L)])
    for frame, _ in moving_l_frames():
        result = tracker.process(frame)[0]
        assert result.polygon is not None, result.message
        assert not self_intersecting_segments(result.polygon).any()
        assert segment_lengths(result.polygon).min() >= MIN_SPACING
        assert signed_area(result.polygon) < 0


def test_resample_does_not_make_a_valid_polygon_cross_itself():
    # B = (2, 2) is crowded (2.8 px to each neighbour); a spike of the contour reaches up to
    # (2, 1), between B and the chord A–C that removing B leaves.
    polygon = np.array([[0, 0], [2, 2], [4, 0], [20, 0], [20, -20], [2.5, -20], [2, 1],
                        [1.5, -20], [-20, -20], [-20, 0]], float)
    assert not self_intersecting_segments(polygon).any()
    assert not self_intersecting_segments(resample(polygon, 3.0, 12.0)).any()


def test_snakes_of_one_batch_do_not_interact():
    frame, _ = draw_l_shape((35, 20), 70, 26, (200, 40, 40), size=(160, 120), noise_sigma=8.0)
    a = ellipse_outline((50, 70), (8, 20), 0, 16)
    b = disc_outline((110, 40), 10, 12)  # in the background, far from the L
    colour = learn_hsv_range(frame, a)
    params = GreedyParameters()

    def fit(snakes):
        regions = [Region.around(s, 24, frame.shape) for s in snakes]
        maps = compute_feature_maps(frame, regions, [colour] * len(snakes), params.window)
        return fit_snakes(snakes, maps, params, (160, 120))

    together = fit([a, b])
    alone_a, alone_b = fit([a]), fit([b])
    assert np.array_equal(together.snakes[0], alone_a.snakes[0])
    assert np.array_equal(together.snakes[1], alone_b.snakes[0])
    assert together.iterations.tolist() == [alone_a.iterations[0], alone_b.iterations[0]]
