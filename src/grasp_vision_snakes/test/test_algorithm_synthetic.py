"""The ruler of the other algorithm tests: synthetic images, true outlines, IoU, distances."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_common.polygons import signed_area
from grasp_testing.synthetic_images import (
    BACKGROUND,
    coverage,
    disc_outline,
    draw_disc,
    draw_l_shape,
    draw_square,
    ellipse_outline,
    l_shape_outline,
    render,
    square_outline,
)
from grasp_vision_snakes.algorithm.segmentation_scores import (
    boundary_distances,
    iou,
    mean_boundary_distance,
)


def box(x0, y0, x1, y1):
    return np.array([[x0, y0], [x0, y1], [x1, y1], [x1, y0]], dtype=float)


def test_coverage_is_the_exact_share_of_each_pixel():
    # Pixel x spans [x - 1/2, x + 1/2]: a box from 10.5 to 20.5 covers pixels 11..20 fully.
    share = coverage(box(10.5, 10.5, 20.5, 20.5), (30, 30))
    assert share.sum() == pytest.approx(100.0)
    assert np.all(share[11:21, 11:21] == 1.0)
    assert share[:, :11].sum() == 0 and share[:, 21:].sum() == 0
    # Shifted by a quarter pixel: the edge pixels are a quarter / three quarters covered.
    shifted = coverage(box(10.75, 10.5, 20.75, 20.5), (30, 30))
    assert shifted[15, 11] == pytest.approx(0.75) and shifted[15, 21] == pytest.approx(0.25)
    assert shifted.sum() == pytest.approx(100.0)


@pytest.mark.parametrize('outline', [
    disc_outline((60, 50), 20),
    square_outline((60, 50), 30, 25.0),
    l_shape_outline((20, 10), 60, 15),
])
def test_coverage_adds_up_to_the_polygon_area(outline):
    assert coverage(outline, (100, 120)).sum() == pytest.approx(abs(signed_area(outline)), rel=2e-3)


def test_coverage_clips_to_the_image():
    assert coverage(box(-5.5, -5.5, 4.5, 4.5), (20, 20)).sum() == pytest.approx(25.0)
    assert coverage(box(100, 100, 110, 110), (20, 20)).sum() == 0


def test_outlines_are_in_the_trackers_winding():
    for outline in (disc_outline((0, 0), 5), ellipse_outline((0, 0), (5, 2), 30, 16),
                    square_outline((0, 0), 4, 10), l_shape_outline((0, 0), 10, 3)):
        assert signed_area(outline) < 0


def test_render_is_deterministic_by_seed_and_noise_has_the_asked_sigma():
    outline = square_outline((40, 30), 20)
    a = render(outline, (200, 40, 40), size=(80, 60), noise_sigma=5.0, seed=3)
    b = render(outline, (200, 40, 40), size=(80, 60), noise_sigma=5.0, seed=3)
    c = render(outline, (200, 40, 40), size=(80, 60), noise_sigma=5.0, seed=4)
    clean = render(outline, (200, 40, 40), size=(80, 60))
    assert a.shape == (60, 80, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.std(a.astype(float) - clean) == pytest.approx(5.0, rel=0.1)
    assert tuple(clean[0, 0]) == BACKGROUND and tuple(clean[30, 40]) == (200, 40, 40)


def test_draw_functions_return_image_and_outline():
    image, outline = draw_disc((50, 40), 15, (40, 200, 40), size=(100, 80))
    assert image.shape == (80, 100, 3) and len(outline) == 256
    assert np.allclose(np.hypot(*(outline - [50, 40]).T), 15)
    image, outline = draw_square((50, 40), 20, (40, 40, 200), size=(100, 80))
    assert sorted(map(tuple, outline)) == [(40, 30), (40, 50), (60, 30), (60, 50)]
    image, outline = draw_l_shape((10, 10), 40, 10, (200, 200, 40), size=(100, 80))
    assert tuple(image[45, 15]) == (200, 200, 40)  # the foot of the L
    assert tuple(image[20, 40]) == BACKGROUND  # the notch of the L


def test_iou_of_polygons():
    a = box(0, 0, 10, 10)
    assert iou(a, a, (20, 30)) == pytest.approx(1.0)
    assert iou(a, box(5, 0, 15, 10), (20, 30)) == pytest.approx(1 / 3)
    assert iou(a, box(12, 0, 20, 10), (20, 30)) == 0.0
    assert iou(a, a[::-1], (20, 30)) == pytest.approx(1.0)  # winding does not matter


def test_iou_of_a_polygon_and_a_mask():
    outline = disc_outline((40, 30), 12)
    mask = coverage(outline, (60, 80)) >= 0.5
    assert iou(outline, mask, (60, 80)) > 0.97
    assert iou(outline, mask.astype(np.uint8) * 255, (60, 80)) > 0.97
    assert iou(outline, np.zeros((60, 80), bool), (60, 80)) == 0.0


def test_boundary_distance_uses_the_segments_not_only_the_vertices():
    square = box(0, 0, 10, 10)
    assert mean_boundary_distance(square, square) == 0.0
    # the midpoint of a side, 3 px out: 3 px from the side (the corners are √34 away)
    assert boundary_distances(np.array([[5.0, 13.0]]), square)[0] == pytest.approx(3.0)
    # a square 1 px larger all round: every point 1 px away; beyond a corner: the diagonal
    assert mean_boundary_distance(box(-1, -1, 11, 11), square) == pytest.approx(np.sqrt(2))
    assert mean_boundary_distance(np.array([[5, -1], [11, 5], [5, 11], [-1, 5]], float),
                                  square) == pytest.approx(1.0)
    assert mean_boundary_distance(np.array([[5.0, 5.0]]), square) == pytest.approx(5.0)
