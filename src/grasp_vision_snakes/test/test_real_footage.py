"""The tracker on a real photograph: shading, specular highlights, printed text, texture.

scikit-image ships a photograph of a red motorcycle (``motorcycle_left.png``). Its tank and
side cover are one red region with a metallic sheen, white lettering and dark shadows, next
to an orange wooden background: nothing like the simulator's flat colours. The camera pans
over it (the image is translated a few pixels a frame, with sensor noise and, in one case,
motion blur). With the paper's HSV box the snake, started by hand inside the tank, grows to
the red region's outline and stays on it; with the histogram appearance it keeps to the
outline it was given (the rest of the red region was its surroundings when it learned) and
moves with it.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from grasp_vision_snakes.algorithm.colour_model import polygon_mask
from grasp_vision_snakes.algorithm.initialisation import polygon_from_colour
from grasp_vision_snakes.algorithm.tracker import ObjectSpec, SnakeTracker, TrackLevel

skimage_data = pytest.importorskip('skimage.data')
PHOTO = Path(skimage_data.__file__).parent / 'motorcycle_left.png'
TANK = np.array([[350, 205], [400, 190], [450, 180], [470, 190], [465, 215], [420, 225],
                 [370, 235], [345, 225]], float)
PAN = 3.0  # px a frame


def panned(photo: np.ndarray, dx: float, rng: np.random.Generator, blur: int) -> np.ndarray:
    shift = np.float32([[1, 0, dx], [0, 1, 0]])
    frame = cv2.warpAffine(photo, shift, (photo.shape[1], photo.shape[0]),
                           borderMode=cv2.BORDER_REFLECT)
    if blur > 1:
        frame = cv2.blur(frame, (blur, 1))
    return np.clip(frame + rng.normal(0, 3, frame.shape), 0, 255).astype(np.uint8)


def iou(a: np.ndarray, b: np.ndarray, shape) -> float:
    ma, mb = polygon_mask(shape, a) > 0, polygon_mask(shape, b) > 0
    return float((ma & mb).sum() / (ma | mb).sum())


@pytest.fixture(scope='module')
def photo() -> np.ndarray:
    if not PHOTO.is_file():
        pytest.skip(f'{PHOTO} is not shipped with this scikit-image')
    return cv2.cvtColor(cv2.imread(str(PHOTO)), cv2.COLOR_BGR2RGB)


@pytest.mark.parametrize('blur', [0, 7], ids=['sharp', 'motion-blur'])
def test_snake_follows_a_real_red_tank_through_a_pan(photo, blur):
    rng = np.random.default_rng(1)
    tracker = SnakeTracker([ObjectSpec('tank', polygon=TANK, appearance='hsv_box')])
    results, frame = [], photo
    for index in range(20):
        frame = panned(photo, PAN * index, rng, blur)
        results.append(tracker.process(frame)[0])
    assert all(r.level != TrackLevel.ERROR for r in results), [r.message for r in results]
    last = results[-1]
    # On the red region: it grew from the hand-placed start to the outline of the red
    # region the tank belongs to (tank and side cover: one colour), and holds only red.
    region = polygon_from_colour(frame, tracker.colour('tank'), spacing_px=2.0)
    assert iou(last.polygon, region, photo.shape[:2]) > 0.75
    assert last.colour_fraction > 0.85
    # Moving with the pan: the front of the tank moves 3 px a frame, and the outline of eight
    # frames ago, shifted by the pan since, still matches (the rear keeps growing slowly
    # along the red side cover, which belongs to the same red region).
    earlier = results[-9].polygon
    front_moved = last.polygon[:, 0].max() - earlier[:, 0].max()
    assert front_moved == pytest.approx(8 * PAN, abs=2 * PAN)
    assert iou(last.polygon, earlier + np.array([8 * PAN, 0.0]), photo.shape[:2]) > 0.85


def test_learned_colour_keeps_the_background_out(photo):
    tracker = SnakeTracker([ObjectSpec('tank', polygon=TANK, appearance='hsv_box')])
    tracker.process(photo)
    colour = tracker.colour('tank')
    hsv = cv2.cvtColor(photo, cv2.COLOR_RGB2HSV)
    mask = colour.mask(hsv) > 0
    # The orange wooden wall (top left) and the grey floor are not "tank".
    assert mask[20:90, 20:120].mean() < 0.1
    assert mask[430:490, 40:200].mean() < 0.05
    # Most of the tank itself is, highlights and lettering included.
    inside = polygon_mask(photo.shape[:2], TANK) > 0
    assert mask[inside].mean() > 0.85


@pytest.mark.parametrize('blur', [0, 7], ids=['sharp', 'motion-blur'])
def test_histogram_snake_moves_with_the_tank_and_stays_on_red(photo, blur):
    rng = np.random.default_rng(1)
    tracker = SnakeTracker([ObjectSpec('tank', polygon=TANK, appearance='histogram')])
    reference = SnakeTracker([ObjectSpec('tank', polygon=TANK, appearance='hsv_box')])
    results, frame = [], photo
    for index in range(20):
        frame = panned(photo, PAN * index, rng, blur)
        results.append(tracker.process(frame)[0])
        reference.process(frame)
    assert all(r.level != TrackLevel.ERROR for r in results), [r.message for r in results]
    last = results[-1]
    red = polygon_mask(photo.shape[:2], polygon_from_colour(frame, reference.colour('tank'),
                                                            spacing_px=2.0)) > 0
    inside = polygon_mask(photo.shape[:2], last.polygon) > 0
    assert red[inside].mean() > 0.9  # on the tank's red, not the wood
    front_moved = last.polygon[:, 0].max() - results[-9].polygon[:, 0].max()
    assert front_moved == pytest.approx(8 * PAN, abs=2 * PAN)
    assert iou(last.polygon, TANK + np.array([19 * PAN, 0.0]), photo.shape[:2]) > 0.5
