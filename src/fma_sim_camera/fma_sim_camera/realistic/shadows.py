"""Soft cast shadows: the parts' outlines moved away from the light, rasterised coarsely, blurred.

The parts stand a little in front of the table and the backdrop (``depth_px``), so the key
light, from direction L (towards the light, z towards the camera), throws each part's
shadow ``depth_px · (−L_x, −L_y) / L_z`` across the image. A light of finite size makes the
shadow's edge soft: a Gaussian of ``softness_px``. The mask is rasterised at a quarter of the
resolution (a soft edge has no detail finer than that), turned into the light it leaves and
scaled back up.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

#: Coarse pixels per image pixel of the mask.
SCALE = 4
#: Fractional bits of OpenCV's fillPoly coordinates.
_SHIFT = 4


def shadow_offset(light: np.ndarray, depth_px: float) -> np.ndarray:
    """Image displacement (px) of a shadow on a plane ``depth_px`` behind the part."""
    lz = max(float(light[2]), 0.2)
    return np.array([-light[0], -light[1]]) * (depth_px / lz)


def shadow_light(polygons: Sequence[np.ndarray], offset: np.ndarray, softness_px: float,
                window: tuple[int, int, int, int], strength: float = 1.0
                ) -> tuple[np.ndarray, tuple[slice, slice]]:
    """The light the shadow leaves, 1 − ``strength`` · shadow (0 in full light, 1 in full
    shadow), as (h', w', 3) float32 for the rows and columns of the window the shadow
    reaches (returned too); 1 everywhere else.

    Only that box is made because the shadow is exactly 0 beyond it (the blur's kernel and
    the scaling's taps are finite): the gripper's shadows reach most of the window, an
    object's a small part of it. The light is made on the coarse grid and scaled up in
    three channels, ready to multiply the window's colours.
    """
    x0, y0, width, height = window
    rows, columns = height // SCALE + 2, width // SCALE + 2
    coarse = np.zeros((rows, columns), dtype=np.float32)
    origin = np.array([x0, y0], dtype=np.float64)
    shapes = []
    for polygon in polygons:
        # Coarse pixel j has its centre at image (j + 0.5) · SCALE − 0.5 from the origin.
        p = (np.asarray(polygon, dtype=np.float64) + offset - origin + 0.5) / SCALE - 0.5
        shapes.append(np.round(p * (1 << _SHIFT)).astype(np.int32))
    if shapes:
        cv2.fillPoly(coarse, shapes, 1.0, lineType=cv2.LINE_AA, shift=_SHIFT)
    sigma = max(softness_px / SCALE, 0.3)
    blurred = cv2.GaussianBlur(coarse, (0, 0), sigma)
    ys = _reach(np.flatnonzero(blurred.any(axis=1)), rows)
    xs = _reach(np.flatnonzero(blurred.any(axis=0)), columns)
    if ys.stop <= ys.start or xs.stop <= xs.start:
        return np.ones((0, 0, 3), dtype=np.float32), (slice(0, 0), slice(0, 0))
    light = cv2.merge([np.float32(1.0) - np.float32(strength) * blurred[ys, xs]] * 3)
    # resize maps coarse centres onto (j + 0.5) · SCALE − 0.5: the grid used above, and
    # the same for a block of whole coarse pixels as for all of them.
    fine = cv2.resize(light, ((xs.stop - xs.start) * SCALE, (ys.stop - ys.start) * SCALE),
                      interpolation=cv2.INTER_LINEAR)
    fine_ys = slice(ys.start * SCALE, min(ys.stop * SCALE, height))
    fine_xs = slice(xs.start * SCALE, min(xs.stop * SCALE, width))
    return (fine[:fine_ys.stop - fine_ys.start, :fine_xs.stop - fine_xs.start],
            (fine_ys, fine_xs))


def _reach(found: np.ndarray, size: int) -> slice:
    """The coarse pixels (of ``size``) from one before the first ``found`` to one after the
    last: a fine pixel takes its value from the two coarse ones either side of it, so
    beyond them the shadow is 0."""
    if found.size == 0:
        return slice(0, 0)
    return slice(max(int(found[0]) - 1, 0), min(int(found[-1]) + 2, size))
