"""Tracker behaviour: bad input, loss detection and re-acquisition, colour models, init."""

from __future__ import annotations

from functools import partial

import cv2
import numpy as np
import pytest

from grasp_common.polygons import InvalidPolygonError, signed_area
from grasp_testing.synthetic_images import (
    BACKGROUND,
    coverage,
    disc_outline,
    draw_disc,
    ellipse_outline,
    render,
    square_outline,
)
from grasp_vision_snakes.algorithm.colour_model import HsvRange, learn_hsv_range
from grasp_vision_snakes.algorithm.geometry import segment_lengths
from grasp_vision_snakes.algorithm.initialisation import polygon_from_colour
from grasp_vision_snakes.algorithm.segmentation_scores import iou, mean_boundary_distance
from grasp_vision_snakes.algorithm.tracker import (
    ObjectSpec,
    SnakeTracker,
    TrackerParameters,
    TrackLevel,
)

#: The paper's object model, which these tests are about (the default would pick the
#: histogram appearance for an object given by a polygon alone).
PaperObject = partial(ObjectSpec, appearance='hsv_box')

W, H = 160, 120
RED, GREEN, BLUE = (200, 40, 40), (40, 200, 40), (40, 40, 200)
RED_RANGE = HsvRange.from_list([170, 100, 100, 10, 255, 255])
GREEN_RANGE = HsvRange.from_list([50, 100, 100, 70, 255, 255])


def scene(discs, noise=4.0, seed=0, background=BACKGROUND):
    """A frame with discs [(centre, radius, colour), ...]."""
    image = np.full((H, W, 3), background, float)
    for centre, radius, colour in discs:
        share = coverage(disc_outline(centre, radius), (H, W))[..., None]
        image = (1 - share) * image + share * np.asarray(colour, float)
    image += np.random.default_rng(seed).normal(0.0, noise, image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def empty(seed=0):
    return scene([], seed=seed)


# --- construction and bad input -------------------------------------------------------------

def test_an_object_needs_a_polygon_or_a_colour():
    with pytest.raises(ValueError, match="object 'finger' needs an initial polygon or a colour"):
        SnakeTracker([ObjectSpec('finger')])


def test_at_least_one_object_with_unique_names():
    with pytest.raises(ValueError, match='at least one object'):
        SnakeTracker([])
    with pytest.raises(ValueError, match='unique'):
        SnakeTracker([ObjectSpec('a', colour=RED_RANGE), ObjectSpec('a', colour=RED_RANGE)])


def test_an_invalid_initial_polygon_is_refused():
    with pytest.raises(InvalidPolygonError, match='collinear'):
        SnakeTracker([PaperObject('a', polygon=[[0, 0], [1, 1], [2, 2]])])


def test_set_polygon_of_an_unknown_object_is_a_key_error():
    tracker = SnakeTracker([ObjectSpec('bolt', colour=RED_RANGE)])
    with pytest.raises(KeyError, match="unknown object 'nut'"):
        tracker.set_polygon('nut', square_outline((50, 50), 10))
    with pytest.raises(InvalidPolygonError):
        tracker.set_polygon('bolt', [[0, 0], [1, 0]])


@pytest.mark.parametrize('frame', [
    np.zeros((H, W, 3), np.float32),  # float image
    np.zeros((H, W, 3), np.float64),
    np.zeros((H, W), np.uint8),  # grey, 2-D
    np.zeros((H, W, 4), np.uint8),  # RGBA
    np.zeros((H, W, 1), np.uint8),
    np.zeros((4, 4, 3), np.uint8),  # too small
    np.zeros((H, W, 3), np.uint16),
], ids=['float32', 'float64', '2-D', '4 channels', '1 channel', '4x4', 'uint16'])
def test_process_refuses_a_wrong_frame_with_a_clear_message(frame):
    tracker = SnakeTracker([ObjectSpec('bolt', colour=RED_RANGE)])
    with pytest.raises(ValueError, match=r'\(H, W, 3\) uint8 RGB frames') as error:
        tracker.process(frame)
    assert str(frame.dtype) in str(error.value) and str(frame.shape) in str(error.value)


def test_process_refuses_something_that_is_not_an_array():
    tracker = SnakeTracker([ObjectSpec('bolt', colour=RED_RANGE)])
    with pytest.raises(ValueError, match=r'\(H, W, 3\) uint8'):
        tracker.process([[0, 0, 0]] * 10)


# --- loss detection and re-acquisition ------------------------------------------------------

def test_an_object_that_disappears_is_reported_lost_and_reacquired_when_it_reappears():
    tracker = SnakeTracker([PaperObject('bolt', polygon=disc_outline((50, 60), 12, 12))])
    for seed in range(3):
        result = tracker.process(scene([((50, 60), 20, RED)], seed=seed))[0]
        assert result.level == TrackLevel.OK and result.polygon is not None
    for seed in range(3):
        result = tracker.process(empty(seed))[0]
        assert result.level == TrackLevel.ERROR
        assert result.polygon is None
        assert result.message.startswith('lost')
    assert tracker.snake('bolt') is None
    # it comes back elsewhere: found again from its (learned) colour
    result = tracker.process(scene([((105, 50), 20, RED)], seed=10))[0]
    assert result.polygon is not None
    assert result.level in (TrackLevel.OK, TrackLevel.WARN)
    assert 'initialised' in result.message
    for seed in range(11, 13):
        result = tracker.process(scene([((105, 50), 20, RED)], seed=seed))[0]
    assert result.level == TrackLevel.OK
    assert iou(result.polygon, disc_outline((105, 50), 20), (H, W)) >= 0.9


def test_a_lost_snake_is_reinitialised_in_the_same_frame_when_its_colour_is_elsewhere():
    """The object jumps far beyond the search region: the snake collapses onto nothing,
    and auto_reinitialize finds the object again from its colour at once."""
    tracker = SnakeTracker([PaperObject('bolt', polygon=disc_outline((35, 35), 12, 12))])
    for seed in range(3):
        tracker.process(scene([((35, 35), 18, RED)], seed=seed))
    result = tracker.process(scene([((125, 85), 18, RED)], seed=5))[0]
    assert result.level == TrackLevel.WARN
    assert result.message.startswith('re-initialised from colour after lost')
    assert iou(result.polygon, disc_outline((125, 85), 18), (H, W)) >= 0.85


def test_without_auto_reinitialize_a_lost_object_stays_lost_until_asked():
    params = TrackerParameters(auto_reinitialize=False)
    tracker = SnakeTracker([PaperObject('bolt', polygon=disc_outline((50, 60), 12, 12))], params)
    tracker.process(scene([((50, 60), 20, RED)]))
    assert tracker.process(empty())[0].level == TrackLevel.ERROR
    back = scene([((105, 50), 20, RED)], seed=3)
    for _ in range(2):
        result = tracker.process(back)[0]
        assert result.level == TrackLevel.ERROR and result.polygon is None
    assert tracker.reinitialise() == []  # it has a (learned) colour
    result = tracker.process(back)[0]
    assert result.polygon is not None and 'initialised from colour' in result.message
    assert iou(result.polygon, disc_outline((105, 50), 20), (H, W)) >= 0.9


def test_reinitialise_names_the_objects_without_a_colour():
    tracker = SnakeTracker([PaperObject('a', polygon=square_outline((40, 40), 20)),
                            ObjectSpec('b', colour=RED_RANGE)])
    assert tracker.reinitialise() == ['a']  # no frame seen yet: nothing learned


def test_an_object_leaving_through_the_image_border_is_lost_not_dragged_along():
    tracker = SnakeTracker([PaperObject('bolt', polygon=disc_outline((100, 60), 16, 16))])
    levels = []
    for k in range(22):
        frame, _ = draw_disc((100 + 5 * k, 60), 20, RED, size=(W, H), noise_sigma=4.0, seed=k)
        result = tracker.process(frame)[0]
        levels.append(result.level)
        if result.polygon is not None:
            assert result.polygon[:, 0].min() >= 0 and result.polygon[:, 0].max() <= W - 1
            assert result.polygon[:, 1].min() >= 0 and result.polygon[:, 1].max() <= H - 1
    assert levels[0] == TrackLevel.OK
    assert TrackLevel.WARN in levels  # touching the border on the way out
    assert levels[-1] == TrackLevel.ERROR and result.polygon is None  # gone


def test_a_generous_initial_polygon_is_tracked_ok_once_settled():
    """The reference area of the loss test follows the snake while it settles."""
    frame = scene([((80, 60), 18, RED)])
    for radius, auto in ((32, True), (45, False), (6, True)):
        params = TrackerParameters(auto_reinitialize=auto)
        start = disc_outline((80, 60), radius, 24)
        tracker = SnakeTracker([PaperObject('bolt', polygon=start, colour=RED_RANGE)], params)
        results = [tracker.process(frame)[0] for _ in range(10)]
        assert results[-1].level == TrackLevel.OK, (radius, results[-1].message)
        assert mean_boundary_distance(results[-1].polygon, disc_outline((80, 60), 18)) < 1.0


def test_an_initial_polygon_outside_the_image_is_reported_lost():
    tracker = SnakeTracker([PaperObject('bolt', polygon=square_outline((300, 200), 20),
                                       colour=RED_RANGE)])
    result = tracker.process(empty())[0]
    assert result.level == TrackLevel.ERROR and result.polygon is None


def test_an_initial_polygon_outside_the_image_without_colour_is_reported_lost():
    tracker = SnakeTracker([PaperObject('bolt', polygon=square_outline((300, 200), 20))])
    result = tracker.process(empty())[0]
    assert result.level == TrackLevel.ERROR and result.polygon is None
    assert 'outside the image' in result.message


# --- several objects ------------------------------------------------------------------------

def test_two_objects_are_tracked_independently_in_order():
    tracker = SnakeTracker([PaperObject('red', polygon=disc_outline((45, 60), 12, 12)),
                            ObjectSpec('green', colour=GREEN_RANGE)])
    assert tracker.names == ['red', 'green']
    for seed in range(4):
        frame = scene([((45, 60), 20, RED), ((115, 60), 20, GREEN)], seed=seed)
        red, green = tracker.process(frame)
    assert (red.name, green.name) == ('red', 'green')
    assert red.level == green.level == TrackLevel.OK
    assert iou(red.polygon, disc_outline((45, 60), 20), (H, W)) >= 0.9
    assert iou(green.polygon, disc_outline((115, 60), 20), (H, W)) >= 0.9


def test_set_polygon_moves_a_snake_and_learns_the_colour_anew():
    tracker = SnakeTracker([PaperObject('thing', polygon=disc_outline((45, 60), 12, 12))])
    frame = scene([((45, 60), 20, RED), ((115, 60), 20, GREEN)])
    tracker.process(frame)
    assert tracker.colour('thing').lower[0] > tracker.colour('thing').upper[0]  # red wraps
    tracker.set_polygon('thing', disc_outline((115, 60), 12, 12)[::-1])  # either winding
    result = tracker.process(frame)[0]
    assert result.message.startswith('initialised from polygon')
    assert 40 <= tracker.colour('thing').lower[0] <= 60 <= tracker.colour('thing').upper[0]
    for _ in range(2):
        result = tracker.process(frame)[0]
    assert iou(result.polygon, disc_outline((115, 60), 20), (H, W)) >= 0.9


# --- automatic initialisation from a colour range -------------------------------------------

def test_polygon_from_colour_finds_the_object():
    frame, outline = draw_disc((70, 55), 25, RED, size=(W, H), noise_sigma=6.0, seed=2)
    polygon = polygon_from_colour(frame, RED_RANGE)
    assert polygon is not None
    assert signed_area(polygon) < 0  # the tracker's winding
    assert iou(polygon, outline, (H, W)) >= 0.9
    assert mean_boundary_distance(polygon, outline) < 1.0
    assert segment_lengths(polygon).mean() == pytest.approx(8.0, rel=0.25)


def test_polygon_from_colour_takes_the_largest_region_and_ignores_specks():
    frame = scene([((40, 40), 12, RED), ((110, 70), 22, RED), ((130, 20), 2, RED)])
    polygon = polygon_from_colour(frame, RED_RANGE)
    assert iou(polygon, disc_outline((110, 70), 22), (H, W)) >= 0.9
    only_specks = scene([((130, 20), 2, RED), ((20, 100), 2, RED)])
    assert polygon_from_colour(only_specks, RED_RANGE) is None


def test_polygon_from_colour_returns_none_when_the_colour_is_absent():
    assert polygon_from_colour(scene([((70, 55), 25, GREEN)]), RED_RANGE) is None
    assert polygon_from_colour(empty(), RED_RANGE) is None


def test_tracker_initialises_from_colour_and_reports_when_it_is_absent():
    tracker = SnakeTracker([ObjectSpec('bolt', colour=RED_RANGE)])
    result = tracker.process(empty())[0]
    assert result.level == TrackLevel.ERROR and result.polygon is None
    assert 'nowhere' in result.message
    result = tracker.process(scene([((70, 55), 25, RED)]))[0]
    assert result.message.startswith('initialised from colour')
    assert iou(result.polygon, disc_outline((70, 55), 25), (H, W)) >= 0.9



def test_clearing_the_colour_of_an_auto_object_switches_it_to_histograms_and_keeps_tracking():
    """``auto`` follows the colour range: without one the object is tracked by histograms
    learned around its current snake (this used to fail on the missing histogram model)."""
    tracker = SnakeTracker([ObjectSpec('bolt', colour=RED_RANGE)])
    frame = scene([((70, 55), 25, RED)])
    for _ in range(3):
        tracker.process(frame)
    assert tracker.appearance_of('bolt') == 'hsv_box'
    tracker.set_colour('bolt', None)
    assert tracker.appearance_of('bolt') == 'histogram'
    for _ in range(8):
        result = tracker.process(frame)[0]
    assert result.level == TrackLevel.OK, result.message
    assert iou(result.polygon, disc_outline((70, 55), 25), (H, W)) >= 0.9
    tracker.posterior('bolt', frame)  # the histogram model exists


# --- learning the colour model --------------------------------------------------------------

def masks_of(frame, colour_range, outline):
    mask = colour_range.mask(cv2.cvtColor(frame, cv2.COLOR_RGB2HSV)) > 0
    share = coverage(outline, (H, W))
    return mask[share >= 1].mean(), mask[share <= 0].mean()


@pytest.mark.parametrize('colour', [(200, 30, 40), (200, 40, 30), (210, 35, 35)],
                         ids=['red-magenta', 'red-orange', 'pure red'])
def test_learn_hsv_range_wraps_the_hue_through_red(colour):
    frame, outline = draw_disc((80, 60), 25, colour, size=(W, H), noise_sigma=6.0, seed=1)
    hues = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV)[coverage(outline, (H, W)) >= 1][:, 0]
    assert (hues < 10).any() and (hues > 170).any()  # the object straddles hue 0
    learned = learn_hsv_range(frame, ellipse_outline((80, 60), (15, 15), 0, 12))
    assert learned.lower[0] > learned.upper[0]  # a wrapping range
    on_object, on_background = masks_of(frame, learned, outline)
    assert on_object >= 0.99 and on_background <= 0.01


@pytest.mark.parametrize('colour', [GREEN, BLUE, (200, 200, 40)], ids=['green', 'blue', 'yellow'])
def test_learn_hsv_range_masks_the_object_and_not_the_background(colour):
    frame, outline = draw_disc((80, 60), 25, colour, size=(W, H), noise_sigma=6.0, seed=1)
    learned = learn_hsv_range(frame, ellipse_outline((80, 60), (15, 15), 0, 12))
    assert learned.lower[0] <= learned.upper[0]
    on_object, on_background = masks_of(frame, learned, outline)
    assert on_object >= 0.99 and on_background <= 0.01


@pytest.mark.parametrize('background', [BACKGROUND, (40, 160, 60), (60, 60, 200)],
                         ids=['grey', 'green', 'blue'])
def test_learn_hsv_range_from_a_contour_that_catches_some_background(background):
    # a contour 5 px too large all round: a fifth of the (eroded) contour is background
    frame, outline = draw_disc((80, 60), 25, (200, 30, 40), size=(W, H), background=background,
                               noise_sigma=6.0, seed=1)
    learned = learn_hsv_range(frame, disc_outline((80, 60), 30, 24))
    on_object, on_background = masks_of(frame, learned, outline)
    assert on_object >= 0.99 and on_background <= 0.01


def test_learn_hsv_range_of_a_grey_object_spans_every_hue():
    frame = render(disc_outline((80, 60), 25), (230, 230, 230), size=(W, H),
                   background=(60, 60, 60), noise_sigma=3.0)
    learned = learn_hsv_range(frame, ellipse_outline((80, 60), (15, 15), 0, 12))
    assert (learned.lower[0], learned.upper[0]) == (0, 179)
    on_object, on_background = masks_of(frame, learned, disc_outline((80, 60), 25))
    assert on_object >= 0.99 and on_background <= 0.01  # told apart by brightness


def test_learn_hsv_range_outside_the_image_is_a_value_error():
    with pytest.raises(ValueError, match='outside the image'):
        learn_hsv_range(empty(), square_outline((500, 500), 10))


@pytest.mark.parametrize(('values', 'message'), [
    ([0, 0, 0, 10, 10], '6 numbers'),
    ([0, 0, 0, 180, 255, 255], 'h bounds must lie in'),
    ([0, 0, 0, 10, 256, 255], 's bounds must lie in'),
    ([0, 200, 0, 10, 100, 255], 's low 200 is above high 100'),
    ([0, 0, float('nan'), 10, 255, 255], 'NaN'),
])
def test_hsv_range_from_list_validates(values, message):
    with pytest.raises(ValueError, match=message):
        HsvRange.from_list(values)


def test_hsv_range_round_trip_and_wrapping_mask():
    assert HsvRange.from_list([170, 100, 100, 10, 255, 255]).as_list() == [170, 100, 100, 10,
                                                                             255, 255]
    hsv = np.array([[[175, 200, 200], [5, 200, 200], [90, 200, 200], [5, 50, 200]]], np.uint8)
    assert (RED_RANGE.mask(hsv)[0] > 0).tolist() == [True, True, False, False]
