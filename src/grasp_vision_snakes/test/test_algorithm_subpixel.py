"""Sub-pixel outline (grasp_vision_snakes.algorithm.subpixel) on exact-coverage synthetic images.

The images give every pixel the share of its area the object covers, as a camera does, so
the true outline is known to a small fraction of a pixel: the refined points must land on it,
and the distance between two refined snakes must follow the true gap through the 1 px of the
paper's contact threshold.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial

import numpy as np
import pytest

from grasp_common.collision import outline_distance, point_to_segment_distances
from grasp_common.polygons import object_on_left
from grasp_testing.synthetic_images import coverage, disc_outline, draw_disc
from grasp_vision_snakes.algorithm.near_contact import NEAR_PX
from grasp_vision_snakes.algorithm.segmentation_scores import (
    boundary_distances,
    mean_boundary_distance,
)
from grasp_vision_snakes.algorithm.subpixel import refine_outline
from grasp_vision_snakes.algorithm.tracker import ObjectSpec, SnakeTracker, TrackerParameters

#: The paper's object model, which these tests are about (the default would pick the
#: histogram appearance for an object given by a polygon alone).
PaperObject = partial(ObjectSpec, appearance='hsv_box')

BACKGROUND = np.array([45.0, 47.0, 53.0])
BOLT = np.array([230.0, 190.0, 40.0])
FINGER = np.array([50.0, 100.0, 230.0])
FINGER_BEIGE = np.array([215.0, 190.0, 155.0])
SIZE = (240, 200)  # (height, width)
#: The coverage is computed on a 16× finer grid: an edge is where it says to 1/32 px,
#: and noise (σ 2 levels against contrasts of 200) adds about as much again.
EDGE_TOLERANCE = 0.08


def box(x0, y0, x1, y1):
    return object_on_left(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float))


def compose(layers, noise=2.0, seed=0):
    """uint8 image of (outline, colour) layers over the background, exact coverage."""
    image = np.broadcast_to(BACKGROUND, (*SIZE, 3)).astype(float)
    for outline, colour in layers:
        share = coverage(outline, SIZE, supersample=16)[..., None]
        image = image * (1.0 - share) + colour * share
    image = image + np.random.default_rng(seed).normal(0.0, noise, image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def true_mask(outline):
    return (coverage(outline, SIZE, supersample=16) >= 0.5).astype(np.uint8) * 255


def pixel_snake(outline, inset=0.0, spacing=6.0):
    """Whole-pixel points along ``outline`` (like a converged greedy snake), every ``spacing``."""
    outline = np.asarray(outline, float)
    closed = np.vstack([outline, outline[:1]])
    steps = np.diff(closed, axis=0)
    lengths = np.hypot(*steps.T)
    s = np.arange(0.0, lengths.sum(), spacing)
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    segment = np.searchsorted(cumulative, s, side='right') - 1
    along = (s - cumulative[segment]) / lengths[segment]
    points = outline[segment] + along[:, None] * steps[segment]
    return np.rint(points)


@pytest.mark.parametrize('edge', [60.0, 60.2, 60.5, 60.75, 60.9])
def test_a_straight_edge_is_found_to_a_tenth_of_a_pixel(edge):
    # a box whose right side is at x = edge: the refined points on that side must be there
    outline = box(20.0, 30.0, edge, 200.0)
    image = compose([(outline, BOLT)])
    snake = pixel_snake(outline)
    refined = refine_outline(image, snake, true_mask(outline), (0, 0))
    right = (np.abs(snake[:, 0] - edge) <= 1.0) & (snake[:, 1] > 40) & (snake[:, 1] < 190)
    assert right.sum() > 10
    assert np.abs(refined[right, 0] - edge).max() < EDGE_TOLERANCE
    assert np.abs(snake[right, 0] - edge).mean() > 0.1 or edge == 60.0  # it did move them


@pytest.mark.parametrize('radius', [16.0, 40.5])
def test_a_disc_outline_lies_on_the_true_circle(radius):
    # every direction of edge: the refinement must bring the points from ~0.3 px to < 0.1 px
    rgb, outline = draw_disc((100.3, 110.6), radius, (200, 40, 40), size=(200, 240),
                             noise_sigma=2.0)
    snake = pixel_snake(outline, spacing=5.0)
    mask = true_mask(outline)
    refined = refine_outline(rgb, snake, mask, (0, 0))
    before = boundary_distances(snake, outline)
    after = boundary_distances(refined, outline)
    assert after.mean() < 0.1
    assert after.max() < 0.35
    assert after.mean() < 0.5 * before.mean()


def test_a_point_off_its_edge_by_a_pixel_still_lands_on_it():
    outline = box(20.0, 30.0, 80.4, 200.0)
    image = compose([(outline, FINGER)])
    snake = pixel_snake(outline)
    right = (np.abs(snake[:, 0] - 80.4) <= 1.0) & (snake[:, 1] > 40) & (snake[:, 1] < 190)
    for shift in (-1.0, 1.0):
        moved = snake.copy()
        moved[right, 0] += shift
        refined = refine_outline(image, moved, true_mask(outline), (0, 0))
        assert np.abs(refined[right, 0] - 80.4).max() < EDGE_TOLERANCE


@pytest.mark.parametrize('edge', [60.0, 60.8])
def test_a_shaded_rim_whose_mask_ends_early_is_refined_onto_its_edge(edge):
    # The right side of a round part away from the light: its colour falls by a third over
    # the last four pixels before the edge (against a dark background), and its colour mask
    # (a threshold above the dark colours) ends two pixels early. The edge is the steepest
    # step, not the mask's change.
    outline = box(20.0, 30.0, edge, 200.0)
    columns = np.arange(SIZE[1]) + 0.5
    shade = 1.0 - 0.35 * np.clip((columns - (edge - 4.0)) / 4.0, 0.0, 1.0)
    share = coverage(outline, SIZE, supersample=16)[..., None]
    lit = FINGER_BEIGE * shade[None, :, None]
    image = BACKGROUND * (1 - share) + lit * share
    image = np.clip(np.rint(image + np.random.default_rng(0).normal(0, 2.0, image.shape)),
                    0, 255).astype(np.uint8)
    mask = true_mask(box(20.0, 30.0, edge - 2.0, 200.0))
    snake = pixel_snake(box(20.0, 30.0, edge - 2.0, 200.0))
    refined = refine_outline(image, snake, mask, (0, 0))
    right = (np.abs(snake[:, 0] - (edge - 2.0)) <= 1.0) & (snake[:, 1] > 40) & (snake[:, 1] < 190)
    assert right.sum() > 10
    # Unmixed around the mask's change they stayed 1–1.5 px inside; around the steepest step
    # about half a pixel (the rim's pixels are darker than the object's colour two pixels
    # in, so they count as partly background).
    assert np.abs(refined[right, 0] - edge).mean() < 0.7


@pytest.mark.parametrize('gap', [0.5, 0.9, 1.0, 1.1, 1.5, 1.8, 2.0, 2.6, 4.0])
@pytest.mark.parametrize('phase', [0.0, 0.25])
def test_the_gap_between_two_objects_is_measured(gap, phase):
    # a finger's flat side ``gap`` px left of a bolt's: their two refined snakes must be
    # ``gap`` apart (the pixel snakes are 1 px or more off), also where the one or two pixels
    # between them mix three colours: the finger's, the background's and the bolt's.
    bolt = box(120.0 + phase, 20.0, 180.0, 220.0)
    finger = box(40.0, 60.0, 120.0 + phase - gap, 180.0)
    image = compose([(bolt, BOLT), (finger, FINGER)])
    bolt_snake = refine_outline(image, pixel_snake(bolt), true_mask(bolt), (0, 0))
    finger_snake = refine_outline(image, pixel_snake(finger), true_mask(finger), (0, 0))
    assert outline_distance(finger_snake, bolt_snake) == pytest.approx(gap, abs=0.15)


def test_touching_objects_are_under_a_third_of_a_pixel_apart():
    # Drawn one over the other (as the simulator does), a pixel both objects share keeps a
    # quarter of the background: the bolt's edge comes out a quarter pixel inside.
    bolt = box(120.0, 20.0, 180.0, 220.0)
    finger = box(40.0, 60.0, 120.0, 180.0)
    image = compose([(bolt, BOLT), (finger, FINGER)])
    bolt_snake = refine_outline(image, pixel_snake(bolt), true_mask(bolt), (0, 0))
    finger_snake = refine_outline(image, pixel_snake(finger), true_mask(finger), (0, 0))
    assert outline_distance(finger_snake, bolt_snake) < 0.3


def test_where_there_is_no_edge_the_points_stay():
    flat = compose([], noise=2.0)
    snake = pixel_snake(disc_outline((100, 120), 30), spacing=6.0)
    full = np.full(SIZE, 255, np.uint8)
    assert np.array_equal(refine_outline(flat, snake, full, (0, 0)), snake)  # no mask change
    empty_mask = np.zeros(SIZE, np.uint8)
    assert np.array_equal(refine_outline(flat, snake, empty_mask, (0, 0)), snake)
    # a mask edge without a colour edge (too little contrast): the points stay too
    outline = disc_outline((100, 120), 30)
    assert np.array_equal(refine_outline(flat, snake, true_mask(outline), (0, 0)), snake)


def test_the_mask_may_be_a_region_of_the_image():
    outline = box(50.0, 50.0, 120.3, 150.0)
    image = compose([(outline, BOLT)])
    snake = pixel_snake(outline)
    whole = refine_outline(image, snake, true_mask(outline), (0, 0))
    region = true_mask(outline)[30:170, 40:140]
    assert np.allclose(refine_outline(image, snake, region, (40, 30)), whole)


def test_the_tracker_publishes_the_refined_outline_and_tracks_on_whole_pixels():
    outline = box(60.0, 50.0, 130.4, 160.7)
    image = compose([(outline, BOLT)])
    start = box(55.0, 45.0, 135.0, 165.0)
    refined_tracker = SnakeTracker([PaperObject('bolt', start)])
    plain_tracker = SnakeTracker([PaperObject('bolt', start)],
                                 replace(TrackerParameters(), subpixel_outline=False))
    for _ in range(6):
        refined = refined_tracker.process(image)[0]
        plain = plain_tracker.process(image)[0]
    assert mean_boundary_distance(refined.polygon, outline) < 0.1
    assert mean_boundary_distance(plain.polygon, outline) > 0.2
    # what is tracked on is the same whole-pixel snake either way
    assert np.array_equal(refined_tracker.snake('bolt'), plain_tracker.snake('bolt'))


@pytest.mark.parametrize('gap', [0.8, 1.0, 1.2, 1.4, 2.0])
def test_a_fingertip_near_a_bolt_is_measured_through_the_tracker(gap):
    # A fingertip of radius 16 px (the simulator's) ``gap`` px from a bolt's side, both
    # tracked: the published tip has points every few px, so its chords do not cut the tip
    # (8 px chords would by up to half a pixel), and the distance is the gap.
    bolt = box(120.0, 20.0, 180.0, 220.0)
    tip = disc_outline((120.0 - gap - 16.0, 120.3), 16.0)
    image = compose([(bolt, BOLT), (tip, FINGER)], seed=3)
    tracker = SnakeTracker([PaperObject('bolt', box(116.0, 16.0, 184.0, 224.0)),
                            PaperObject('tip', disc_outline((120.0 - gap - 16.0, 120.3), 20.0,
                                                           count=16))])
    for _ in range(8):
        results = {r.name: r.polygon for r in tracker.process(image)}
    tip_segments = np.hypot(*np.diff(np.vstack([results['tip'], results['tip'][:1]]), axis=0).T)
    assert tip_segments.max() <= 5.5  # the tip got points; the bolt's straight sides did not
    # Away from the tip the bolt gets points at its corners only; within NEAR_PX of the
    # tip its side is sampled every pixel for the fit across the gap (near_contact).
    to_tip = point_to_segment_distances(results['bolt'], results['tip']).min(axis=1)
    assert (to_tip > NEAR_PX).sum() <= len(tracker.snake('bolt')) + 4 * 10
    assert outline_distance(results['tip'], results['bolt']) == pytest.approx(gap, abs=0.2)
