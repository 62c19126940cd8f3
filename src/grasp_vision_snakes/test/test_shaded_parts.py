"""Round parts under a key light: their rim away from the light is the object's colour darkened.

A tube (a soft finger) lit from one side is bright on that side and falls to a fraction of
its brightness at the other rim, with the same hue and saturation. The histograms learn the
object from its inside, shrunk away from the contour, so the dark rim's colours are seen in
neither histogram; they must still count as the object (their chromaticity is the object's),
or the snake settles pixels inside the true outline on that side.
"""

from __future__ import annotations

import numpy as np

from grasp_testing.synthetic_images import coverage
from grasp_vision_snakes.algorithm.appearance import HistogramAppearance

H, W = 200, 160
BEIGE = np.array([215.0, 190.0, 155.0])
BACKDROP = np.array([50.0, 53.0, 60.0])
LEFT, RIGHT, TOP, BOTTOM = 60.3, 92.7, 30.4, 170.6  # the tube's sides, px


def shaded_tube(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(RGB image, outline): a vertical tube lit from the left on a dark bluish backdrop.

    Lambert shading of a cylinder with the light 25° to the left of the camera plus a little
    ambient: the brightness falls steeply over the last pixels of the right rim, to a
    quarter of the brightest part's."""
    outline = np.array([[LEFT, TOP], [LEFT, BOTTOM], [RIGHT, BOTTOM], [RIGHT, TOP]])
    share = coverage(outline, (H, W))[..., None]
    u = np.clip((np.arange(W) + 0.5 - (LEFT + RIGHT) / 2) / ((RIGHT - LEFT) / 2), -1, 1)
    normal_x, normal_z = u, np.sqrt(1 - u * u)
    light = np.array([-np.sin(np.radians(25)), np.cos(np.radians(25))])
    shade = 0.25 + 0.75 * np.maximum(normal_x * light[0] + normal_z * light[1], 0.0)
    tube = BEIGE * shade[None, :, None]
    rng = np.random.default_rng(seed)
    image = (1 - share) * BACKDROP + share * tube + rng.normal(0, 3.0, (H, W, 3))
    return np.clip(np.rint(image), 0, 255).astype(np.uint8), outline


def test_the_dark_rim_of_a_shaded_tube_is_object_like():
    image, outline = shaded_tube()
    model = HistogramAppearance.learn(image, outline)
    posterior = model.posterior(image)
    rows = slice(int(TOP) + 10, int(BOTTOM) - 10)
    # The last two whole pixels inside the dark (right) rim, and the backdrop beyond it.
    rim = posterior[rows, int(RIGHT) - 2:int(RIGHT)]
    beyond = posterior[rows, int(RIGHT) + 2:int(RIGHT) + 6]
    assert np.mean(rim > 128) > 0.8  # without the back-off: 0 (all exactly one half)
    assert np.mean(beyond < 128) > 0.9

