"""The feature maps' fast paths compute exactly what their plain definitions give.

``compute_feature_maps`` takes the Sobel on each region grown by one pixel (not on the whole
padded patch), counts object pixels with an 8-bit box sum and a table (not a float blur of
mask / 255), and ``HsvRange.mask`` tests a wrapping hue range as every hue minus the gap (not
two ranges OR-ed). Each is checked, to the bit, against the plain version it replaced: the
maps feed the greedy energies, where a last-bit difference can flip a tie.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from grasp_testing.synthetic_images import disc_outline, ellipse_outline, render
from grasp_vision_snakes.algorithm.colour_model import HsvRange, learn_hsv_range
from grasp_vision_snakes.algorithm.features import Region, compute_feature_maps, edge_strength


def plain_mask(colour: HsvRange, hsv: np.ndarray) -> np.ndarray:
    lo, hi = np.array(colour.lower, np.uint8), np.array(colour.upper, np.uint8)
    if lo[0] <= hi[0]:
        return cv2.inRange(hsv, lo, hi)
    low_part = cv2.inRange(hsv, lo, np.array([179, hi[1], hi[2]], np.uint8))
    high_part = cv2.inRange(hsv, np.array([0, lo[1], lo[2]], np.uint8), hi)
    return cv2.bitwise_or(low_part, high_part)


def plain_edge_strength(rgb: np.ndarray, blur_sigma: float) -> np.ndarray:
    image = rgb
    if blur_sigma > 0:
        size = 2 * int(np.ceil(2 * blur_sigma)) + 1
        image = cv2.GaussianBlur(image, (size, size), blur_sigma)
    gx = cv2.Sobel(image, cv2.CV_16S, 1, 0, ksize=3)
    gy = cv2.Sobel(image, cv2.CV_16S, 0, 1, ksize=3)
    magnitude = cv2.add(cv2.absdiff(gx, 0), cv2.absdiff(gy, 0))
    if magnitude.ndim == 2:
        return magnitude
    channels = cv2.split(magnitude)
    strongest = channels[0]
    for channel in channels[1:]:
        strongest = cv2.max(strongest, channel)
    return strongest


def plain_feature_maps(rgb, regions, colours, window, blur_sigma, closing_px):
    """The maps of each region cut from its whole padded patch: (edges, fractions, masks)."""
    pad = window // 2 + 2 + int(np.ceil(2 * blur_sigma))
    h, w = rgb.shape[:2]
    edges, fractions, masks = [], [], []
    for region, colour in zip(regions, colours, strict=True):
        px0, py0 = max(region.x0 - pad, 0), max(region.y0 - pad, 0)
        px1, py1 = min(region.x1 + pad, w), min(region.y1 + pad, h)
        patch = np.ascontiguousarray(rgb[py0:py1, px0:px1])
        inner = (slice(region.y0 - py0, region.y1 - py0), slice(region.x0 - px0, region.x1 - px0))
        edges.append(plain_edge_strength(patch, blur_sigma)[inner].ravel())
        mask = plain_mask(colour, cv2.cvtColor(patch, cv2.COLOR_RGB2HSV))
        if closing_px > 0:
            kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * closing_px + 1,) * 2)
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)
        masks.append(mask[inner])
        fraction = cv2.blur(mask.astype(np.float32) / 255.0, (window, window),
                            borderType=cv2.BORDER_REPLICATE)
        fractions.append(fraction[inner].ravel())
    return edges, fractions, masks


def assert_same(actual: np.ndarray, expected: np.ndarray) -> None:
    assert actual.dtype == expected.dtype and actual.shape == expected.shape
    assert np.array_equal(actual, expected)  # to the bit


def assert_maps_are_plain(rgb, regions, colours, window=5, blur_sigma=1.0, closing_px=2):
    maps = compute_feature_maps(rgb, regions, colours, window, blur_sigma, closing_px)
    edges, fractions, masks = plain_feature_maps(rgb, regions, colours, window, blur_sigma,
                                                 closing_px)
    assert_same(maps.edge, np.concatenate(edges) if edges else np.zeros(0, np.int16))
    assert_same(maps.fraction,
                np.concatenate(fractions) if fractions else np.zeros(0, np.float32))
    assert len(maps.masks) == len(masks)
    for actual, expected in zip(maps.masks, masks, strict=True):
        assert_same(actual, expected)
    sizes = np.array([len(e) for e in edges], dtype=np.intp)
    assert_same(maps.offsets, np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp))
    return maps


def test_a_wrapping_hue_range_is_its_two_ranges_for_every_pair_of_bounds():
    hue, sat = np.meshgrid(np.arange(256), [0, 49, 50, 120, 200, 201, 255], indexing='ij')
    hsv = np.stack([hue, sat, 255 - sat], axis=-1).astype(np.uint8)  # every H, even ≥ 180
    pairs = [(lo, hi) for lo in range(180) for hi in range(lo)]  # lo > hi: wrapping
    for lo, hi in pairs:
        colour = HsvRange((lo, 50, 54), (hi, 200, 206))
        assert_same(colour.mask(hsv), plain_mask(colour, hsv))
    assert HsvRange((10, 0, 0), (9, 255, 255)).mask(hsv)[:180].all()  # an empty gap: all hues


def test_a_hue_range_on_random_hsv_images_is_the_plain_mask():
    rng = np.random.default_rng(4)
    for _ in range(300):
        hsv = rng.integers(0, 256, (int(rng.integers(1, 40)), int(rng.integers(1, 40)), 3),
                           dtype=np.uint8)
        lower = (int(rng.integers(0, 180)), int(rng.integers(0, 200)), int(rng.integers(0, 200)))
        upper = (int(rng.integers(0, 180)), int(rng.integers(lower[1], 256)),
                 int(rng.integers(lower[2], 256)))
        colour = HsvRange(lower, upper)
        assert_same(colour.mask(hsv), plain_mask(colour, hsv))


@pytest.mark.parametrize('channels', [0, 3])
@pytest.mark.parametrize('blur_sigma', [0.0, 0.4, 1.0, 2.0])
def test_edge_strength_is_the_plain_one(channels, blur_sigma):
    rng = np.random.default_rng(channels + int(10 * blur_sigma))
    sizes = [(1, 1), (4, 1), (1, 4), (2, 3)]  # 1×1 and 4×1: OpenCV's scalar-or-array quirk
    sizes += [(int(rng.integers(1, 70)), int(rng.integers(1, 70))) for _ in range(20)]
    for height, width in sizes:
        shape = (height, width, channels) if channels else (height, width)
        image = rng.integers(0, 256, shape, dtype=np.uint8)
        assert_same(edge_strength(image, blur_sigma), plain_edge_strength(image, blur_sigma))


def random_scene(rng, height, width):
    """Noisy frame with a few coloured discs; colours learned on them (some wrap through red)."""
    background = tuple(int(v) for v in rng.integers(60, 200, 3))
    frame = render(disc_outline((width * 0.4, height * 0.5), min(height, width) * 0.3),
                   (200, 30, 40), (width, height), background, 6.0, int(rng.integers(1000)))
    for _ in range(2):
        centre = rng.uniform(0, 1, 2) * (width, height)
        colour = tuple(int(v) for v in rng.integers(0, 256, 3))
        cv2.circle(frame, tuple(int(v) for v in centre), int(rng.integers(3, 30)), colour, -1)
    return frame


@pytest.mark.parametrize('window, blur_sigma, closing_px', [
    (5, 1.0, 2),  # the tracker's defaults
    (3, 0.0, 0),
    (7, 0.5, 1),
    (5, 2.0, 5),  # closing reaches past the pad: the patch's border shows, as it did
    (15, 1.0, 3),
    (17, 1.0, 2),  # 289 pixels a box: counts past 8 bits, the plain blur
], ids=['defaults', 'w3-no-blur', 'w7', 'wide-closing', 'w15', 'w17'])
def test_feature_maps_are_the_plain_definition(window, blur_sigma, closing_px):
    rng = np.random.default_rng(window * 100 + closing_px)
    for trial in range(25):
        height, width = int(rng.integers(20, 160)), int(rng.integers(20, 160))
        frame = random_scene(rng, height, width)
        if trial % 3 == 0:  # a crop of a larger frame: strided rows
            frame = np.pad(frame, ((3, 4), (5, 6), (0, 0)))[3:-4, 5:-6]
        count = trial % 4  # none, one (not joined), two or three regions
        regions = [Region.around(rng.uniform(-15, max(height, width) + 15, (5, 2)),
                                 int(rng.integers(0, 25)), frame.shape) for _ in range(count)]
        outline = disc_outline((width * 0.4, height * 0.5), min(height, width) * 0.2)
        red = learn_hsv_range(frame, outline)
        colours = [red if i % 2 == 0 else HsvRange((170, 40, 40), (10, 255, 255))
                   for i in range(count)]
        assert_maps_are_plain(frame, regions, colours, window, blur_sigma, closing_px)


def test_feature_maps_of_tiny_frames_are_plain():
    """Patches of 1 to a few pixels: borders everywhere, and 1×1 and 4×1 masks (where
    OpenCV would read a scalar second operand as an array)."""
    rng = np.random.default_rng(12)
    for trial in range(300):
        height, width = int(rng.integers(1, 13)), int(rng.integers(1, 13))
        frame = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
        regions = [Region.around(rng.uniform(-3, 15, (3, 2)), int(rng.integers(0, 4)),
                                 frame.shape) for _ in range(trial % 3)]
        colours = [HsvRange((0, 0, 0), (179, 255, 255)), HsvRange((150, 0, 0), (30, 255, 255))]
        assert_maps_are_plain(frame, regions, colours[:len(regions)],
                              int(rng.choice([3, 4, 5, 7])), float(rng.choice([0.0, 1.0])),
                              int(rng.choice([0, 1, 2])))


def test_feature_maps_of_snakes_on_a_tracked_object_are_plain_and_not_trivial():
    frame = render(ellipse_outline((150, 110), (60, 45), 20), (210, 35, 30), (320, 240),
                   (90, 140, 90), 6.0, 5)
    snakes = [ellipse_outline((150, 110), (66, 50), 20, 40),
              ellipse_outline((300, 225), (30, 30), 0, 16)]  # past the right and bottom edges
    colour = learn_hsv_range(frame, snakes[0])
    assert colour.lower[0] > colour.upper[0]  # the red wraps: the gap path is used
    regions = [Region.around(s, 24, frame.shape) for s in snakes]
    maps = assert_maps_are_plain(frame, regions, [colour] * 2)
    first = maps.fraction[:maps.offsets[1]]
    assert (first == 0).any() and (first == 1).any() and ((first > 0) & (first < 1)).any()
    assert maps.edge.max() > 100
