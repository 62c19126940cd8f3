"""Snakes converge onto the boundary of uniformly coloured objects (synthetic images).

The images are rendered with anti-aliased edges and Gaussian noise; their true outlines are
known exactly (grasp_vision_snakes.synthetic). A "fit" here is SnakeTracker.process run on a
few noisy frames of a static object, cycled: each frame is at most 20 greedy iterations.
"""

from __future__ import annotations

from functools import cache, partial
import itertools

import numpy as np
import pytest

from grasp_testing.synthetic_images import (
    draw_disc,
    draw_l_shape,
    draw_square,
    ellipse_outline,
    square_outline,
)
from grasp_vision_snakes.algorithm.colour_model import HsvRange, learn_hsv_range
from grasp_vision_snakes.algorithm.segmentation_scores import (
    boundary_distances,
    iou,
    mean_boundary_distance,
)
from grasp_vision_snakes.algorithm.tracker import (
    ObjectSpec,
    SnakeTracker,
    TrackerParameters,
    with_greedy,
)

#: The paper's object model, which these tests are about (the default would pick the
#: histogram appearance for an object given by a polygon alone).
PaperObject = partial(ObjectSpec, appearance='hsv_box')

RED = (200, 40, 40)
SMALL = (160, 120)  # (width, height)
LARGE = (240, 180)
NOISE = 4.0


def render_frames(shape: str, size=SMALL, colour=RED, seeds=range(4), angle=0.0, noise=NOISE):
    """Noisy frames of one static object, and its true outline."""
    frames = []
    for seed in seeds:
        if shape == 'disc':
            radius = 30 if size == SMALL else 50
            image, outline = draw_disc((size[0] / 2, size[1] / 2), radius, colour, size=size,
                                       noise_sigma=noise, seed=seed)
        elif shape == 'square':
            side = 56 if size == SMALL else 90
            image, outline = draw_square((size[0] / 2, size[1] / 2), side, colour, angle,
                                         size=size, noise_sigma=noise, seed=seed)
        else:
            corner, extent, thickness = ((45, 25), 70, 26) if size == SMALL else ((65, 35), 110, 40)
            image, outline = draw_l_shape(corner, extent, thickness, colour, size=size,
                                          noise_sigma=noise, seed=seed)
        frames.append(image)
    return frames, outline


@cache
def frames_of(shape: str, size=SMALL, angle=0.0):
    frames, outline = render_frames(shape, size, angle=angle)
    return tuple(frames), outline


def fit(frames, start, count, colour=None, params=None):
    """The tracker's result after ``count`` frames (cycling through ``frames``)."""
    tracker = SnakeTracker([PaperObject('object', polygon=start, colour=colour)], params)
    for index in range(count):
        result = tracker.process(frames[index % len(frames)])[0]
        assert result.polygon is not None, result.message
    return result


# Starting polygons on the 160×120 images (objects centred on (80, 60)).
INSIDE_L = np.array([[50, 30], [64, 30], [64, 86], [110, 86], [110, 90], [50, 90]], float)
STARTS = {
    ('disc', 'inside'): ellipse_outline((80, 60), (16, 16), 0, 16),
    ('disc', 'outside'): ellipse_outline((80, 60), (45, 45), 0, 24),
    ('square', 'inside'): ellipse_outline((80, 60), (16, 16), 0, 16),
    ('square', 'outside'): ellipse_outline((80, 60), (45, 45), 0, 24),
    ('L', 'inside'): INSIDE_L,
    ('L', 'outside'): np.array([[38, 18], [122, 18], [122, 102], [38, 102]], float),
}


@pytest.mark.parametrize('shape', ['disc', 'square', 'L'])
@pytest.mark.parametrize('side', ['inside', 'outside'])
def test_snake_converges_onto_the_boundary(shape, side):
    frames, outline = frames_of(shape)
    start = STARTS[shape, side]
    colour = None
    if side == 'outside':
        # Learned inside the initial polygon, the colour would be the background's.
        colour = learn_hsv_range(frames[0], STARTS[shape, 'inside'])
    assert mean_boundary_distance(start, outline) > 5  # it has some way to go
    result = fit(frames, start, 10 if shape != 'L' else 12, colour)
    assert mean_boundary_distance(result.polygon, outline) < 1.0
    assert iou(result.polygon, outline, frames[0].shape[:2]) >= 0.9  # all round, not one side


def test_snake_started_outside_with_a_given_colour_range():
    frames, outline = frames_of('disc')
    red = HsvRange.from_list([170, 100, 100, 10, 255, 255])
    result = fit(frames, STARTS['disc', 'outside'], 8, red)
    assert mean_boundary_distance(result.polygon, outline) < 1.0


# --- the result does not depend much on the initial shape -----------------------------------

def large_starts(shape):
    if shape == 'L':  # inside the foot of the L, corner at (65, 35), 110 px, 40 px thick
        return {
            'circle': ellipse_outline((85, 115), (14, 14), 0, 16),
            'square': square_outline((85, 115), 24, 0),
            'rotated ellipse': ellipse_outline((85, 100), (30, 10), 80, 16),
        }
    centre = np.array([120.0, 90.0])
    return {
        'circle': ellipse_outline(centre, (25, 25), 0, 16),
        'square': square_outline(centre, 40, 0),
        'rotated ellipse': ellipse_outline(centre + np.array([3.0, -2.0]), (30, 15), 35, 16),
    }


@pytest.mark.parametrize('shape', ['disc', 'square', 'L'])
def test_result_does_not_depend_on_the_initial_shape(shape):
    frames, outline = frames_of(shape, LARGE, 10.0 if shape == 'square' else 0.0)
    results = {
        name: fit(frames, start, 12 if shape == 'L' else 6).polygon
        for name, start in large_starts(shape).items()
    }
    for name, polygon in results.items():
        assert mean_boundary_distance(polygon, outline) < 1.0, name
    for a, b in itertools.combinations(results, 2):
        apart = max(mean_boundary_distance(results[a], results[b]),
                    mean_boundary_distance(results[b], results[a]))
        assert apart <= 1.0, (a, b)
        assert iou(results[a], results[b], frames[0].shape[:2]) >= 0.95, (a, b)


# --- colour invariance ----------------------------------------------------------------------

PURE_ISH = {'red': (200, 40, 40), 'green': (40, 200, 40), 'blue': (40, 40, 200)}


@pytest.mark.parametrize('shape', ['disc', 'L'])
def test_same_object_in_red_green_or_blue_gives_the_same_snake_noiseless(shape):
    results = {}
    for name, colour in PURE_ISH.items():
        frames, outline = render_frames(shape, colour=colour, seeds=[0], noise=0.0)
        results[name] = fit(frames, STARTS[shape, 'inside'], 8).polygon
        assert mean_boundary_distance(results[name], outline) < 1.0
    for a, b in itertools.combinations(results, 2):
        apart = max(mean_boundary_distance(results[a], results[b]),
                    mean_boundary_distance(results[b], results[a]))
        assert apart <= 0.5, (a, b)


@pytest.mark.parametrize('shape', ['disc', 'square', 'L'])
def test_same_object_in_red_green_or_blue_gives_the_same_snake_with_noise(shape):
    """The same noisy frames with their channels permuted: red → green → blue."""
    frames, outline = frames_of(shape)
    results = {}
    for name, order in (('red', [0, 1, 2]), ('green', [2, 0, 1]), ('blue', [1, 2, 0])):
        permuted = [np.ascontiguousarray(frame[..., order]) for frame in frames]
        assert tuple(permuted[0][60, 80]) == tuple(np.array(frames[0][60, 80])[order])
        results[name] = fit(permuted, STARTS[shape, 'inside'], 10).polygon
        assert mean_boundary_distance(results[name], outline) < 1.0
    for a, b in itertools.combinations(results, 2):
        apart = max(mean_boundary_distance(results[a], results[b]),
                    mean_boundary_distance(results[b], results[a]))
        assert apart <= 0.5, (a, b)


# --- corner relaxation ----------------------------------------------------------------------

def test_corner_relaxation_keeps_square_corners_sharper_on_average():
    """β → 0 at corners: the snake passes closer to the true corners than without.

    On average over start shapes, rotations and noise (about 4.0 px against 5.0 px here),
    and in most cases, not in every one (1 of these 12 goes the other way). Either way the
    corners are cut by several pixels: no term pulls a control point *along* an edge into
    the corner, so the snake chamfers it, and the relaxation only applies at a point that is
    already a curvature maximum on a strong edge.
    """
    size = SMALL
    corner_distance = {True: [], False: []}
    starts = [ellipse_outline((80, 60), (20, 20), 0, 16),
              ellipse_outline((80, 60), (24, 14), 30, 16)]
    for angle, noise, start in itertools.product((0.0, 20.0, 45.0), (0.0, 5.0), starts):
        frames = []
        for seed in range(4):
            image, outline = draw_square((80, 60), 60, RED, angle, size=size,
                                         noise_sigma=noise, seed=seed)
            frames.append(image)
        for relaxation in (True, False):
            params = with_greedy(TrackerParameters(), corner_relaxation=relaxation)
            polygon = fit(frames, start, 8, params=params).polygon
            # the square's 4 corners against the snake's outline (point to segment)
            corner_distance[relaxation].append(boundary_distances(outline, polygon).mean())
    with_relaxation = np.mean(corner_distance[True])
    without = np.mean(corner_distance[False])
    assert with_relaxation < without - 0.3
    better = np.less(corner_distance[True], corner_distance[False])
    assert better.sum() > len(better) / 2

