"""The pure parts of real-scene tracking: colour posteriors, image motion, mean shift, the
search for a lost object, and the DAVIS measures the benchmark reports."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from grasp_vision_snakes.algorithm.appearance import (
    HistogramAppearance,
    posterior_map,
    sample_masks,
)
from grasp_vision_snakes.algorithm.colour_model import polygon_mask
from grasp_vision_snakes.algorithm.image_motion import estimate_motion, mean_shift, to_gray
from grasp_vision_snakes.algorithm.initialisation import polygon_from_posterior
from grasp_vision_snakes.algorithm.segmentation_scores import (
    boundary_map,
    contour_accuracy,
    polygon_from_mask,
    polygon_to_mask,
    region_similarity,
    sequence_mean,
)

SQUARE = np.array([[40, 40], [80, 40], [80, 80], [40, 80]], float)


def two_colour_image(inside=(200, 30, 30), outside=(30, 30, 200), shape=(120, 120)):
    image = np.zeros((*shape, 3), np.uint8)
    image[:] = outside
    image[polygon_mask(shape, SQUARE) > 0] = inside
    return image


def test_posterior_separates_the_learned_colours_and_is_unknown_for_unseen_ones():
    image = two_colour_image()
    model = HistogramAppearance.learn(image, SQUARE, margin_px=10)
    posterior = model.posterior(image)
    assert posterior.dtype == np.uint8 and posterior.shape == image.shape[:2]
    assert posterior[60, 60] > 250 and posterior[5, 5] < 5
    green = np.full((4, 4, 3), (30, 200, 30), np.uint8)  # seen in neither
    assert model.posterior(green).max() == 128  # P = 1/2, × 255, rounded
    assert model.separability() > 0.99


def test_posterior_map_is_the_table_looked_up_at_each_pixels_bin():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (30, 40, 3), np.uint8)
    table = rng.random((16, 16, 16)).astype(np.float32)
    expected = np.rint(table[image[..., 0] // 16, image[..., 1] // 16, image[..., 2] // 16]
                       * 255).astype(np.uint8)
    assert np.array_equal(posterior_map(image, table), expected)


def test_sample_masks_are_disjoint_and_leave_excluded_pixels_out():
    exclude = np.zeros((120, 120), np.uint8)
    exclude[:, :20] = 255
    samples = sample_masks((120, 120), SQUARE, (0, 0), 3, 6, exclude)
    inside, band, rest = (m > 0 for m in (samples.inside, samples.band, samples.rest))
    assert not (inside & band).any() and not (band & rest).any() and not (inside & rest).any()
    assert not (inside | band | rest)[:, :20].any()
    assert inside[60, 60] and not inside[41, 60]  # shrunk by 3 px
    assert band[60, 86] and rest[60, 100]


def test_updates_follow_the_light_but_refuse_an_inside_that_is_not_the_object():
    image = two_colour_image()
    model = HistogramAppearance.learn(image, SQUARE, margin_px=10)
    # Warmer, dimmer light: the red turns orange (a darkening alone keeps its hue and
    # saturation, and the brightness back-off already knows it).
    lit = np.clip(image * np.array([0.7, 2.2, 1.0]), 0, 255).astype(np.uint8)
    assert model.posterior(lit)[60, 60] < 200  # the orange was never seen
    followed = model
    for _ in range(30):
        followed = followed.updated(lit, SQUARE, rate=0.2, margin_px=10)
    assert followed.posterior(lit)[60, 60] > 200
    # A snake that slid onto the background teaches nothing.
    off = SQUARE + np.array([50.0, 0.0])
    assert model.updated(image, off, rate=0.5, margin_px=10) is model
    assert model.updated(image, SQUARE, rate=0.0) is model


def test_learning_refuses_a_contour_without_pixels():
    with pytest.raises(ValueError):
        HistogramAppearance.learn(two_colour_image(), SQUARE + 1000)


def textured_frame(seed=0, shape=(200, 240)):
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (shape[0] // 4, shape[1] // 4), np.uint8)
    return cv2.GaussianBlur(cv2.resize(small, shape[::-1], interpolation=cv2.INTER_LINEAR),
                            (3, 3), 0.8)


@pytest.mark.parametrize('angle, scale, shift', [(0.0, 1.0, (3.0, -2.0)), (6.0, 1.1, (2.0, 1.0)),
                                                 (-4.0, 0.93, (-5.0, 3.0))])
def test_motion_recovers_a_similarity_of_the_object(angle, scale, shift):
    before = textured_frame()
    centre = (120.0, 100.0)
    matrix = cv2.getRotationMatrix2D(centre, angle, scale)
    matrix[:, 2] += shift
    after = cv2.warpAffine(before, matrix, before.shape[::-1], flags=cv2.INTER_LINEAR)
    polygon = np.array([[80, 60], [160, 60], [160, 140], [80, 140]], float)
    estimate = estimate_motion(before, after, polygon)
    assert estimate is not None and estimate.inliers >= 8
    assert estimate.scale == pytest.approx(scale, abs=0.01)
    assert np.abs(estimate.apply(polygon) - (polygon @ matrix[:, :2].T + matrix[:, 2])).max() < 0.5


def test_motion_is_not_measured_on_a_flat_object():
    flat = np.full((200, 240), 128, np.uint8)
    polygon = np.array([[80, 60], [160, 60], [160, 140], [80, 140]], float)
    assert estimate_motion(flat, flat, polygon) is None


def test_to_gray_takes_rgb():
    assert to_gray(np.zeros((10, 10, 3), np.uint8)).shape == (10, 10)


def test_mean_shift_centres_the_window_on_the_blob():
    posterior = np.zeros((100, 100), np.uint8)
    cv2.circle(posterior, (56, 44), 10, 255, -1)
    shift = mean_shift(posterior, (40, 30, 20, 20))  # centred on (50, 40)
    assert shift == pytest.approx((6, 4), abs=1.0)
    assert mean_shift(np.zeros((100, 100), np.uint8), (40, 30, 20, 20)) is None
    assert mean_shift(posterior, (40, 30, 1, 20)) is None


def test_a_lost_object_is_found_again_on_its_posterior_nearby_not_far_away():
    image = two_colour_image(shape=(200, 300))
    model = HistogramAppearance.learn(image, SQUARE, margin_px=10)
    moved = np.zeros_like(image)
    moved[:] = (30, 30, 200)
    near, far = SQUARE + np.array([30.0, 20.0]), SQUARE + np.array([200.0, 100.0])
    for where in (near, far):
        moved[polygon_mask(moved.shape[:2], where) > 0] = (200, 30, 30)
    found = polygon_from_posterior(moved, model, SQUARE, radius_factor=2.0,
                                   expected_area=1600.0)
    assert found is not None
    assert np.allclose(found.mean(axis=0), near.mean(axis=0), atol=2.0)
    nothing = np.full_like(image, 30)
    assert polygon_from_posterior(nothing, model, SQUARE) is None


def disc_mask(shape, centre, radius):
    mask = np.zeros(shape, np.uint8)
    cv2.circle(mask, centre, radius, 1, -1)
    return mask > 0


def test_region_similarity_and_its_empty_cases():
    a = disc_mask((100, 100), (50, 50), 20)
    assert region_similarity(a, a) == 1.0
    assert region_similarity(a, ~a) == 0.0
    empty = np.zeros((100, 100), bool)
    assert region_similarity(empty, empty) == 1.0
    half = a.copy()
    half[:, 50:] = False
    assert region_similarity(half, a) == pytest.approx(half.sum() / a.sum())


def test_contour_accuracy_tolerates_boundaries_within_the_davis_tolerance():
    shape = (480, 854)  # tolerance: ceil(0.008 · 979.8) = 8 px
    truth = disc_mask(shape, (400, 240), 100)
    assert contour_accuracy(truth, truth) == 1.0
    assert contour_accuracy(disc_mask(shape, (400, 240), 105), truth) == 1.0
    assert contour_accuracy(disc_mask(shape, (400, 240), 130), truth) == 0.0
    empty = np.zeros(shape, bool)
    assert contour_accuracy(empty, empty) == 1.0 and contour_accuracy(empty, truth) == 0.0
    assert boundary_map(truth).sum() == pytest.approx(2 * np.pi * 100, rel=0.3)


def test_sequence_mean_leaves_out_the_first_and_last_frames():
    assert sequence_mean([0.0, 0.5, 0.7, 0.0]) == pytest.approx(0.6)
    assert sequence_mean([0.4, 0.6]) == pytest.approx(0.5)


def test_polygon_from_mask_round_trips_through_polygon_to_mask():
    truth = disc_mask((120, 160), (80, 60), 30)
    polygon = polygon_from_mask(truth)
    assert region_similarity(polygon_to_mask(polygon, truth.shape), truth) > 0.95
    assert polygon_from_mask(np.zeros((10, 10), bool)) is None
    assert not polygon_to_mask(None, (10, 10)).any()
