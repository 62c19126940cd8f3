"""Soft cast shadows: the parts' outlines moved away from the light, rasterised coarsely, blurred.

The parts stand a little in front of the table and the backdrop (``depth_px``), so the key
light, from direction L (towards the light, z towards the camera), throws each part's
shadow ``depth_px · (−L_x, −L_y) / L_z`` across the image. A light of finite size makes the
shadow's edge soft: a Gaussian of ``softness_px``. The mask is rasterised at a quarter of the
resolution (a soft edge has no detail finer than that) and scaled back up.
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


def shadow_mask(polygons: Sequence[np.ndarray], offset: np.ndarray, softness_px: float,
                window: tuple[int, int, int, int]) -> tuple[np.ndarray, tuple[slice, slice]]:
    """The shadow in the window, 1 in full shadow, 0 in full light: (h', w') float32 of the
    rows and columns of the window it reaches (returned too); 0 everywhere else.

    Only that box is returned because the shadow is exactly 0 beyond it (the blur's kernel
    and the scaling's taps are finite), so darkening the window there would multiply by 1:
    the gripper's shadows reach most of the window, an object's a small part of it.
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
    full = cv2.resize(blurred, (columns * SCALE, rows * SCALE), interpolation=cv2.INTER_LINEAR)
    # resize maps coarse centres onto (j + 0.5) · SCALE − 0.5: the grid used above. A fine
    # pixel takes its value from the two coarse ones either side of it: where both are 0 so
    # is it, so the shadow reaches from one coarse pixel before the first non-zero one to one
    # after the last.
    ys = _reach(np.flatnonzero(blurred.any(axis=1)), height)
    xs = _reach(np.flatnonzero(blurred.any(axis=0)), width)
    return full[ys, xs], (ys, xs)


def _reach(found: np.ndarray, size: int) -> slice:
    """The fine pixels (of ``size``) whose value comes from the coarse pixels ``found``."""
    if found.size == 0:
        return slice(0, 0)
    start = min(max((int(found[0]) - 1) * SCALE, 0), size)
    return slice(start, max(min((int(found[-1]) + 2) * SCALE, size), start))
