"""The gap fit across two edges (gap_fit) and the outlines refitted near contact
(near_contact), on profiles and images whose edges are known exactly."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_common.collision import outline_distance
from grasp_common.contact_pairs import pair_key
from grasp_vision_snakes.algorithm.gap_fit import (
    blur_errors,
    blur_from_errors,
    coverage_below,
    fit_gaps,
    locate_gaps,
)
from grasp_vision_snakes.algorithm.near_contact import GapMemory, refine_near_contact

FINGER = np.array([200.0, 170.0, 140.0])
BOLT = np.array([100.0, 105.0, 110.0])
GAP = np.array([30.0, 32.0, 36.0])


def render_profile(a: float, b: float, sigma: float, length: int = 20,
                   shading: float = 15.0) -> np.ndarray:
    """Pixels 0 … length − 1 of: the finger's colour darkening by ``shading`` levels a
    pixel towards its edge a, the gap's from a to b, the bolt's from b on (brightening
    inwards by half as much); blurred by σ and averaged over each pixel, on a fine grid."""
    step = 0.002
    x = np.arange(-0.5, length - 0.5, step) + step / 2
    finger = FINGER[None] + shading * np.maximum(a - x, 0.0)[:, None]
    bolt = BOLT[None] + 0.5 * shading * np.maximum(x - b, 0.0)[:, None]
    scene = np.where((x < a)[:, None], finger, np.where((x < b)[:, None], GAP[None], bolt))
    if sigma > 0:
        half = int(5 * sigma / step)
        kernel = np.exp(-0.5 * (np.arange(-half, half + 1) * step / sigma) ** 2)
        kernel /= kernel.sum()
        padded = np.pad(scene, ((half, half), (0, 0)), mode='edge')
        scene = np.stack([np.convolve(padded[:, c], kernel, mode='valid')
                          for c in range(3)], axis=1)
    return scene.reshape(length, -1, 3).mean(axis=1)


def test_coverage_is_the_pixel_share_below_the_edge():
    centres = np.arange(5, dtype=np.float64)
    sharp = coverage_below(np.array(2.3), centres, 0.0)
    assert np.allclose(sharp, [1, 1, 0.8, 0, 0])
    blurred = coverage_below(np.array(2.3), centres, 0.6)
    assert blurred.sum() == pytest.approx(sharp.sum(), abs=1e-4)  # blur moves, keeps, light
    assert np.all(np.diff(blurred) <= 0) and 0 < blurred[3] < 0.2


@pytest.mark.parametrize('sigma', [0.0, 0.6])
@pytest.mark.parametrize('width', [3.0, 1.5, 1.0, 0.6, 0.3])
def test_both_edges_are_found_across_a_narrow_gap(sigma, width):
    for a in (7.1, 7.45, 7.8):
        b = a + width
        profile = render_profile(a, b, sigma)[None]
        # started off by up to half a pixel, as a snake's outline is
        fa, fb, _ = fit_gaps(profile, np.array([a + 0.4]), np.array([b - 0.5]),
                             GAP[None], sigma)
        assert fa[0] == pytest.approx(a, abs=0.1)
        assert fb[0] == pytest.approx(b, abs=0.1)
        assert fb[0] - fa[0] == pytest.approx(width, abs=0.15)


@pytest.mark.parametrize('sigma', [0.0, 0.6])
@pytest.mark.parametrize(('off_a', 'off_b'), [(-2.5, 0.0), (1.2, 0.0), (0.0, 2.4),
                                              (-2.0, 1.5)])
def test_starts_pixels_off_are_located_first(sigma, off_a, off_b):
    """An outline 1-3 px off (a snake on a fingertip's shaded rim, a gap's shadow taken for
    the finger): the fit alone, searching 1.5 px, cannot reach the edge; located first, it
    does. Starts already close are kept for the fine fit."""
    a, b = 11.3, 13.3
    profile = render_profile(a, b, sigma, length=28)[None]
    start_a, start_b = np.array([a + off_a]), np.array([b + off_b])
    alone, _, _ = fit_gaps(profile, start_a, start_b, GAP[None], sigma)
    assert abs(alone[0] - a) > 0.3 or abs(off_a) < 1.5
    located = locate_gaps(profile, start_a, start_b, GAP[None], sigma)
    fa, fb, _ = fit_gaps(profile, *located, GAP[None], sigma)
    assert fa[0] == pytest.approx(a, abs=0.1)
    assert fb[0] == pytest.approx(b, abs=0.1)
    near = (np.array([a + 0.4]), np.array([b - 0.5]))
    kept = locate_gaps(profile, *near, GAP[None], sigma)
    assert np.array_equal(kept[0], near[0]) and np.array_equal(kept[1], near[1])


def test_touching_objects_fit_no_gap():
    profile = render_profile(7.3, 7.3, 0.6)[None]
    fa, fb, _ = fit_gaps(profile, np.array([7.0]), np.array([8.0]), GAP[None], 0.6)
    assert fb[0] - fa[0] < 0.1


def test_the_blur_is_the_sigma_that_fits_best():
    rng = np.random.default_rng(3)
    for true_sigma in (0.0, 0.6, 1.0):
        starts = 7.2 + 0.13 * np.arange(8)
        profiles = np.stack([render_profile(a, a + 3.5, true_sigma) for a in starts])
        profiles += rng.normal(0.0, 2.0, profiles.shape)
        errors = blur_errors(profiles, starts + 0.3, starts + 3.2, np.tile(GAP, (8, 1)))
        assert blur_from_errors(errors) == pytest.approx(true_sigma, abs=0.12)


def _disc_image(centres: list[tuple[float, float]], radius: float, colours: list[np.ndarray],
                size: tuple[int, int] = (80, 120), supersample: int = 8) -> np.ndarray:
    """Discs of ``colours`` on the gap's colour, each pixel the exact mean of its area
    (supersampled)."""
    height, width = size
    ys, xs = np.mgrid[0:height * supersample, 0:width * supersample]
    fx = (xs + 0.5) / supersample - 0.5
    fy = (ys + 0.5) / supersample - 0.5
    image = np.broadcast_to(GAP, (*fx.shape, 3)).copy()
    for (cx, cy), colour in zip(centres, colours, strict=True):
        image[(fx - cx) ** 2 + (fy - cy) ** 2 < radius ** 2] = colour
    return image.reshape(height, supersample, width, supersample, 3).mean(axis=(1, 3))


def _circle(cx: float, cy: float, radius: float, count: int = 64) -> np.ndarray:
    angle = np.linspace(0, 2 * np.pi, count, endpoint=False)
    return np.column_stack((cx + radius * np.cos(angle), cy - radius * np.sin(angle)))


def test_outlines_near_contact_are_moved_onto_the_gap_fitted_edges():
    """Two discs 1.5 px apart, then 0.7: the outlines given 0.6 px inside each disc
    (as a shaded rim makes them; at 0.7 px one of them 2.5 px inside, as a snake holding a
    fingertip's rim) come out the true distance apart, once the gap's colour
    and the blur were seen on a wide gap; the memory is per pair and updated."""
    radius, memory = 16.0, GapMemory()
    names = ['left', 'right']
    for gap in (4.0, 3.8, 3.6, 1.5, 0.7):
        centres = [(40.2, 40.3), (40.2 + 2 * radius + gap, 40.3)]
        image = np.round(_disc_image(centres, radius, [FINGER, BOLT]))
        # the last, narrowest gap with the left outline 2.5 px inside its disc
        inset = 2.5 if gap < 1 else 0.6
        outlines = [_circle(centres[0][0], centres[0][1], radius - inset),
                    _circle(centres[1][0], centres[1][1], radius - 0.6)]
        refined = refine_near_contact(image, outlines, names, memory)
        assert refined[0].shape[0] >= outlines[0].shape[0]  # samples added where near
        seen = outline_distance(refined[0], refined[1])
        if gap <= 2:
            assert seen == pytest.approx(gap, abs=0.15)
        else:  # measured on the wide gaps
            assert memory.blur == pytest.approx(0.0, abs=0.15)
            assert np.allclose(memory.gap_colour[pair_key('left', 'right')], GAP, atol=4)


def test_far_apart_outlines_and_an_unmeasured_gap_are_left_as_they_are():
    memory = GapMemory()
    image = np.round(_disc_image([(30.0, 40.0), (75.0, 40.0)], 12.0, [FINGER, BOLT]))
    outlines = [_circle(30.0, 40.0, 12.0), _circle(75.0, 40.0, 12.0)]
    same = refine_near_contact(image, outlines, ['a', 'b'], memory)
    assert all(np.array_equal(x, y) for x, y in zip(same, outlines, strict=True))
    # Near from the start (no wide gap seen yet): nothing to fit with, nothing moved.
    image = np.round(_disc_image([(30.0, 40.0), (55.0, 40.0)], 12.0, [FINGER, BOLT]))
    outlines = [_circle(30.0, 40.0, 11.5), _circle(55.0, 40.0, 11.5)]
    kept = refine_near_contact(image, outlines, ['a', 'b'], GapMemory())
    assert outline_distance(kept[0], kept[1]) == pytest.approx(
        outline_distance(outlines[0], outlines[1]), abs=1e-9)


def test_a_pair_found_touching_is_not_refitted_while_its_outlines_overlap():
    radius, memory = 16.0, GapMemory()
    for gap in (4.0, 3.8, 3.6, 0.0):
        centres = [(40.2, 40.3), (40.2 + 2 * radius + gap, 40.3)]
        image = np.round(_disc_image(centres, radius, [FINGER, BOLT]))
        refine_near_contact(image, [_circle(cx, cy, radius - 0.6) for cx, cy in centres],
                            ['left', 'right'], memory)
    assert memory.touching == {pair_key('left', 'right')}
    overlapping = [_circle(40.2, 40.3, radius + 0.5), _circle(40.2 + 2 * radius, 40.3, radius)]
    kept = refine_near_contact(image, overlapping, ['left', 'right'], memory)
    assert all(np.array_equal(x, y) for x, y in zip(kept, overlapping, strict=True))
    assert memory.touching == {pair_key('left', 'right')}
    # Apart again: fitted, and no longer touching.
    centres = [(40.2, 40.3), (40.2 + 2 * radius + 2.0, 40.3)]
    image = np.round(_disc_image(centres, radius, [FINGER, BOLT]))
    apart = refine_near_contact(image, [_circle(cx, cy, radius - 0.6) for cx, cy in centres],
                                ['left', 'right'], memory)
    assert outline_distance(apart[0], apart[1]) == pytest.approx(2.0, abs=0.15)
    assert memory.touching == set()
