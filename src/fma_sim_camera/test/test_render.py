"""Rendering: deterministic per seed, and segmentable by colour as the tracker assumes."""

from __future__ import annotations

import colorsys
from dataclasses import replace

import cv2
import numpy as np
import pytest

from fma_sim_camera.render import Layer, Renderer
from fma_sim_camera.scenario import load_scenario
from fma_sim_camera.world import World

DT = 1.0 / 30.0


def test_same_seed_renders_the_same_image_and_another_seed_does_not():
    a = World.from_scenario('touch').step(DT, {'finger1_a': 50e3}).image
    b = World.from_scenario('touch').step(DT, {'finger1_a': 50e3}).image
    np.testing.assert_array_equal(a, b)
    scenario = load_scenario('touch')
    other_noise = World(scenario, noise_seed=9).step(DT, {'finger1_a': 50e3}).image
    assert not np.array_equal(a, other_noise)
    # Only the noise differs: same picture underneath.
    assert np.abs(a.astype(int) - other_noise.astype(int)).mean() < 4.0
    # The noise changes from frame to frame, deterministically.
    world = World(scenario)
    first, second = world.step(DT).image, world.step(DT).image
    assert not np.array_equal(first, second)


def test_noise_level_is_what_the_scenario_says():
    scenario = load_scenario('touch')
    quiet = World(replace(scenario, render=replace(scenario.render, noise_std=0.0)))
    noisy = World(replace(scenario, render=replace(scenario.render, noise_std=5.0)))
    clean, grainy = quiet.step(DT).image, noisy.step(DT).image
    difference = grainy.astype(float) - clean.astype(float)
    assert difference.std() == pytest.approx(5.0, rel=0.05)
    assert abs(difference.mean()) < 0.1


def test_antialiased_edges_and_shading():
    spec = replace(load_scenario('touch').render, noise_std=0.0, shading=0.3)
    renderer = Renderer(spec, 100, 100)
    square = np.array([[20.5, 20.25], [20.5, 80.25], [80.5, 80.25], [80.5, 20.25]])
    image = renderer.render([Layer(square, (200, 40, 40))], 0.0, 0)
    red = image[..., 0].astype(int)
    assert 40 < red[19, 50] < 180 or 40 < red[20, 50] < 180  # a partly covered edge row
    assert red[25, 25] > red[75, 75]  # lit from the top left
    flat = Renderer(replace(spec, shading=0.0), 100, 100).render(
        [Layer(square, (200, 40, 40))], 0.0, 0)
    assert tuple(flat[50, 50]) == (200, 40, 40)


def test_lighting_drift_and_blur():
    base = replace(load_scenario('touch').render, noise_std=0.0)
    square = [Layer(np.array([[20.0, 20.0], [20.0, 80.0], [80.0, 80.0], [80.0, 20.0]]),
                    (200, 40, 40), shaded=False)]
    drifting = Renderer(replace(base, lighting_drift=0.2, drift_period=4.0), 100, 100)
    at_rest = drifting.render(square, 0.0, 0)
    brighter = drifting.render(square, 1.0, 1)  # a quarter period: gain 1.2
    assert brighter[50, 50, 0] == pytest.approx(min(255, 1.2 * at_rest[50, 50, 0]), abs=1)
    blurred = Renderer(replace(base, blur_sigma=2.0), 100, 100).render(square, 0.0, 0)
    sharp = Renderer(base, 100, 100).render(square, 0.0, 0)
    edge = np.abs(np.diff(sharp[50, :, 0].astype(int))).max()
    assert np.abs(np.diff(blurred[50, :, 0].astype(int))).max() < edge / 2


def iou(mask_a: np.ndarray, mask_b: np.ndarray) -> float:
    return float((mask_a & mask_b).sum() / (mask_a | mask_b).sum())


@pytest.mark.parametrize(('name', 'seed'), [('touch', 0), ('grasp_extract', 0),
                                            ('grasp_extract', 11), ('slip', 3)])
def test_largest_region_of_each_colour_is_the_object(name, seed):
    """What the tracker's automatic initialisation relies on."""
    world = World.from_scenario(name, seed=seed)
    chambers = {f'{f.name}_a': 70e3 for f in world.scenario.fingers}
    frame = world.step(DT, chambers)  # fingers bent, touching the objects
    hsv = cv2.cvtColor(frame.image, cv2.COLOR_RGB2HSV)
    for part, (h_lo, s_lo, v_lo, h_hi, _, _) in world.scenario.color_ranges().items():
        hue = hsv[..., 0]
        in_hue = (hue >= h_lo) & (hue <= h_hi) if h_lo <= h_hi else (hue >= h_lo) | (hue <= h_hi)
        mask = (in_hue & (hsv[..., 1] >= s_lo) & (hsv[..., 2] >= v_lo)).astype(np.uint8)
        _, labels, stats, _ = cv2.connectedComponentsWithStats(mask)
        largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        region = labels == largest
        truth = np.zeros(mask.shape, np.uint8)
        cv2.fillPoly(truth, [np.round(frame.truth[part]).astype(np.int32)], 1)
        # The palm hides nothing of the truth: the truth starts at the palm's edge.
        assert iou(region, truth.astype(bool)) > 0.9, part
        assert mask.sum() < 1.1 * truth.sum()  # nothing else has its colour


def test_colour_ranges_for_a_tracker():
    ranges = load_scenario('touch').color_ranges()
    assert ranges['finger1'] == [170, 90, 60, 10, 255, 255]  # red wraps through 0
    h_lo, _, _, h_hi, _, _ = ranges['block']
    hue = colorsys.rgb_to_hsv(*(c / 255 for c in load_scenario('touch').object('block').color))
    assert h_lo < hue[0] * 180 < h_hi
