"""Tracking a disc that moves faster than the search window (paper: the balloon's purpose).

"Snake formulations without the E_balloon force tend to collapse in upon themselves when an
object disappears or when an object moves too quickly." The disc (radius 28, σ = 4 noise)
runs round a circle of radius 50 at a constant speed; the 5×5 window lets a point move 2 px
per iteration.
"""

from __future__ import annotations

from functools import cache, partial
import itertools

import numpy as np

from grasp_testing.synthetic_images import disc_outline, draw_disc, ellipse_outline
from grasp_vision_snakes.algorithm.segmentation_scores import iou
from grasp_vision_snakes.algorithm.tracker import (
    ObjectSpec,
    SnakeTracker,
    TrackerParameters,
    TrackLevel,
    with_greedy,
)

#: The paper's object model, which these tests are about (the default would pick the
#: histogram appearance for an object given by a polygon alone).
PaperObject = partial(ObjectSpec, appearance='hsv_box')

SIZE = (240, 180)
RADIUS = 28.0
FRAMES = 60
RED = (200, 40, 40)


def centre(frame: int, speed: float) -> np.ndarray:
    angle = frame * speed / 50.0  # arc length `speed` per frame on a circle of radius 50
    return np.array([120.0 + 50.0 * np.cos(angle), 90.0 + 50.0 * np.sin(angle)])


@cache
def sequence(speed: float, frames: int = FRAMES):
    """(frames, true outlines) of the moving disc, σ = 4 noise, a new seed each frame."""
    rendered = [draw_disc(centre(k, speed), RADIUS, RED, size=SIZE, noise_sigma=4.0, seed=k)
                for k in range(frames)]
    return tuple(r[0] for r in rendered), tuple(r[1] for r in rendered)


def track(params, speed, start, stop_below=None):
    """IoU and level of every frame; stops early once IoU < ``stop_below`` (a failure)."""
    frames, outlines = sequence(speed)
    tracker = SnakeTracker([PaperObject('disc', polygon=start)], params)
    ious, levels = [], []
    for frame, outline in zip(frames, outlines, strict=True):
        result = tracker.process(frame)[0]
        levels.append(result.level)
        ious.append(0.0 if result.polygon is None else iou(result.polygon, outline, (180, 240)))
        if stop_below is not None and ious[-1] < stop_below:
            break
    return np.array(ious), levels


ON_OUTLINE = disc_outline(centre(0, 8.0), RADIUS, 16)  # a snake already locked on
INSIDE = ellipse_outline(centre(0, 8.0), (RADIUS - 6, RADIUS - 6), 0, 16)
NO_PREDICTION = TrackerParameters(motion_prediction=False)


def test_the_disc_moves_faster_than_the_window():
    assert np.linalg.norm(centre(1, 8.0) - centre(0, 8.0)) > 7.9
    assert NO_PREDICTION.greedy.window == 5  # a point can move 2 px per iteration


def test_balloon_tracks_8_px_per_frame_without_motion_prediction():
    ious, levels = track(NO_PREDICTION, 8.0, ON_OUTLINE)
    assert len(ious) == FRAMES
    assert ious.min() >= 0.9, f'IoU {ious.min():.3f} at frame {ious.argmin()}'
    assert TrackLevel.ERROR not in levels


def test_balloon_tracks_8_px_per_frame_from_a_snake_started_inside():
    ious, levels = track(NO_PREDICTION, 8.0, INSIDE)
    assert ious.min() >= 0.9, f'IoU {ious.min():.3f} at frame {ious.argmin()}'
    assert TrackLevel.ERROR not in levels


def test_without_the_balloon_the_same_sequence_is_lost():
    params = with_greedy(NO_PREDICTION, delta=0.0)
    ious, levels = track(params, 8.0, ON_OUTLINE, stop_below=0.9)
    assert ious.min() < 0.9 or TrackLevel.ERROR in levels
    assert len(ious) < 10  # and soon: within a few frames


def test_without_the_balloon_a_static_disc_is_still_tracked():
    """The control of the test above: it is the motion, not delta = 0 alone, that loses it."""
    params = with_greedy(NO_PREDICTION, delta=0.0)
    frames, outlines = sequence(0.0, 10)
    tracker = SnakeTracker([PaperObject('disc', polygon=ON_OUTLINE)], params)
    for frame, outline in zip(frames, outlines, strict=True):
        result = tracker.process(frame)[0]
        assert result.level != TrackLevel.ERROR
        assert iou(result.polygon, outline, (180, 240)) >= 0.9


def test_motion_prediction_tracks_8_px_per_frame():
    ious, levels = track(TrackerParameters(), 8.0, INSIDE)
    assert ious.min() >= 0.9, f'IoU {ious.min():.3f} at frame {ious.argmin()}'
    assert TrackLevel.ERROR not in levels


def test_motion_prediction_tracks_what_the_balloon_alone_cannot():
    ious, _ = track(TrackerParameters(), 16.0, ON_OUTLINE)
    assert ious.min() >= 0.9, f'IoU {ious.min():.3f} at frame {ious.argmin()}'
    ious_alone, _ = track(NO_PREDICTION, 16.0, ON_OUTLINE, stop_below=0.9)
    assert ious_alone.min() < 0.9


def settled(params) -> bool:
    """Whether a snake on one static frame, repeated, stops changing after convergence."""
    frame, _ = draw_disc((80, 60), 30, RED, size=(160, 120), noise_sigma=4.0, seed=0)
    tracker = SnakeTracker([PaperObject('disc', polygon=ellipse_outline((80, 60), (16, 16),
                                                                        0, 16))], params)
    polygons = [tracker.process(frame)[0].polygon for _ in range(30)]
    last = polygons[10:]
    return all(len(a) == len(b) and np.array_equal(a, b) for a, b in itertools.pairwise(last))


def test_without_motion_prediction_a_snake_on_a_static_object_comes_to_rest():
    assert settled(NO_PREDICTION)


def test_with_motion_prediction_a_snake_on_a_static_object_comes_to_rest():
    assert settled(TrackerParameters())
