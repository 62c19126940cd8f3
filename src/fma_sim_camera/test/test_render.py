"""Rendering: deterministic per seed, and segmentable by colour as the tracker assumes."""

from __future__ import annotations

import colorsys
from dataclasses import replace

import cv2
import numpy as np
import pytest

from fma_sim_camera.render import Layer, Renderer, area_coverage, area_coverages
from fma_sim_camera.scenario import load_scenario
from fma_sim_camera.world import World
from grasp_common.polygons import signed_area

DT = 1.0 / 30.0
#: Sub-pixel positions the coverage tests put shapes at.
OFFSETS = [(0.0, 0.0), (0.25, 0.5), (0.3, 0.7), (0.5, 0.5), (0.77, 0.13), (0.9, 0.41)]


def square(x: float, y: float, side: float) -> np.ndarray:
    return np.array([[x, y], [x, y + side], [x + side, y + side], [x + side, y]])


def disc(cx: float, cy: float, radius: float, points: int = 180) -> np.ndarray:
    angle = np.linspace(0.0, 2.0 * np.pi, points, endpoint=False)
    return np.column_stack((cx + radius * np.cos(angle), cy - radius * np.sin(angle)))


def rotated_rectangle(cx: float, cy: float, w: float, h: float, degrees: float) -> np.ndarray:
    corners = np.array([[-w, -h], [-w, h], [w, h], [w, -h]]) * 0.5
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return corners @ np.array([[c, s], [-s, c]]) + (cx, cy)


def white_on_black(size: int = 100) -> Renderer:
    """A renderer whose image is 255 × coverage: no background, shading, noise."""
    spec = replace(load_scenario('touch').render, background_top=(0, 0, 0),
                   background_bottom=(0, 0, 0), noise_std=0.0, shading=0.0)
    return Renderer(spec, size, size)


def rendered_coverage(polygon: np.ndarray, size: int = 100) -> np.ndarray:
    image = white_on_black(size).render([Layer(polygon, (255, 255, 255))], 0.0, 0)
    return image[..., 0].astype(float) / 255.0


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


@pytest.mark.parametrize(('dx', 'dy'), OFFSETS)
def test_coverage_of_a_pixel_is_the_area_it_has_inside_the_polygon(dx, dy):
    """Exact coverage: no outward bias (OpenCV's LINE_AA fill gave ~128.6 px² here)."""
    shapes = {'square': square(40.0 + dx, 30.0 + dy, 10.0),
              'disc': disc(50.0 + dx, 50.0 + dy, 12.3),
              'rotated rectangle': rotated_rectangle(50.0 + dx, 45.0 + dy, 31.0, 9.5, 27.0)}
    for name, polygon in shapes.items():
        area = abs(signed_area(polygon))
        exact = area_coverage(polygon, 0, 0, 100, 100)
        assert exact.sum() == pytest.approx(area, rel=1e-6), name
        assert exact.min() >= 0.0 and exact.max() <= 1.0
        image = rendered_coverage(polygon)  # through the renderer, rounded to 8 bits
        assert image.sum() == pytest.approx(area, rel=0.005), name
        if name == 'square':
            assert abs(image.sum() - 100.0) < 1.0
    # The square pixel by pixel: the product of the overlaps of its sides with the pixel's.
    x0, y0 = 40.0 + dx, 30.0 + dy
    centres = np.arange(100.0)
    along_x = np.clip(np.minimum(centres + 0.5, x0 + 10) - np.maximum(centres - 0.5, x0), 0, 1)
    along_y = np.clip(np.minimum(centres + 0.5, y0 + 10) - np.maximum(centres - 0.5, y0), 0, 1)
    np.testing.assert_allclose(area_coverage(shapes['square'], 0, 0, 100, 100),
                               np.outer(along_y, along_x), atol=1e-6)
    # A polygon of many vertices (not the rectangle shortcut) gives the same numbers.
    many = np.concatenate([np.linspace(a, b, 7, endpoint=False) for a, b in
                           zip(shapes['square'], np.roll(shapes['square'], -1, axis=0),
                               strict=True)])
    np.testing.assert_allclose(area_coverage(many, 0, 0, 100, 100),
                               np.outer(along_y, along_x), atol=1e-6)


@pytest.mark.parametrize('edge', [0.0, 0.1, 0.25, 0.3, 0.5, 0.62, 0.9])
def test_a_vertical_edge_is_where_the_polygon_says(edge):
    """The edge recovered from the row profile (sum of coverage along a row)."""
    left, right = 20.0 + edge, 61.0
    polygon = np.array([[left, 10.3], [left, 40.6], [right, 40.6], [right, 10.3]])
    bent = np.array([[left, 10.3], [left, 40.6], [right, 40.6], [right, 30.0], [right, 10.3]])
    for shape in (polygon, bent):  # the rectangle shortcut and the general path
        image = rendered_coverage(shape)
        for row in (15, 25, 35):
            recovered = right - image[row].sum()
            assert abs(recovered - left) < 0.05, (row, recovered)
        exact = area_coverage(shape, 0, 0, 100, 100)[25].astype(float)
        assert abs(right - exact.sum() - left) < 1e-5  # float32 coverage


def test_coverage_of_parts_outside_the_window_and_several_windows_at_once():
    table = np.array([[-10.0, 42.25], [-10.0, 90.0], [90.0, 90.0], [90.0, 42.25]])
    coverage = area_coverage(table, 0, 40, 50, 10)
    np.testing.assert_allclose(coverage[:2], 0.0, atol=1e-9)  # rows 40, 41 end at 41.5
    np.testing.assert_allclose(coverage[2], 0.25, atol=1e-9)  # row 42: [42.25, 42.5]
    np.testing.assert_allclose(coverage[3:], 1.0, atol=1e-9)
    shapes = [disc(30.0, 30.0, 8.0), table, rotated_rectangle(60.0, 20.0, 20.0, 6.0, 40.0)]
    windows = [(20, 20, 21, 21), (0, 40, 50, 10), (45, 5, 30, 30)]
    for together, (shape, window) in zip(area_coverages(shapes, windows), zip(shapes, windows,
                                                                            strict=True),
                                         strict=True):
        np.testing.assert_allclose(together, area_coverage(shape, *window), atol=1e-9)


def test_cached_layers_and_the_window_path_give_the_same_frames():
    """Reusing unchanged bottom layers and compositing only around the moving ones is the
    same arithmetic as compositing every layer of the frame."""
    world = World.from_scenario('grasp_extract')
    steps = ([{'finger1_a': p, 'finger2_a': p} for p in (0.0, 20e3, 45e3, 45e3)]
             + [{}] * 3)
    spec = world.scenario.render
    for index, pressures in enumerate(steps):
        frame = world.step(DT, pressures, z=0.0 if index < 4 else 0.03)
        layers = world.layers()
        fresh = Renderer(spec, world.projection.width, world.projection.height, world.scenario.seed)
        np.testing.assert_array_equal(frame.image, fresh.render(layers, world.time, index + 1))
        # Lighting drift takes the whole-frame path; at time 0 its gain is exactly 1.
        whole = Renderer(replace(spec, lighting_drift=0.1), world.projection.width,
                         world.projection.height, world.scenario.seed)
        np.testing.assert_array_equal(frame.image, whole.render(layers, 0.0, index + 1))


def test_noise_is_white_new_every_frame_and_a_function_of_seed_and_frame():
    spec = replace(load_scenario('touch').render, noise_std=3.0)
    renderer = Renderer(spec, 640, 480, seed=4)
    first, second = renderer.noise(7), renderer.noise(8)
    assert first.std() == pytest.approx(3.0, rel=0.01)
    assert abs(first.mean()) < 0.01
    np.testing.assert_array_equal(first, Renderer(spec, 640, 480, seed=4).noise(7))
    assert not np.array_equal(first, Renderer(spec, 640, 480, seed=5).noise(7))

    def correlation(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])

    assert abs(correlation(first, second)) < 0.01  # the same pixel in two frames
    assert abs(correlation(first[:, :-1], first[:, 1:])) < 0.01  # neighbours in a frame
    assert abs(correlation(first[:, :, 0], first[:, :, 1])) < 0.01  # channels of a pixel
