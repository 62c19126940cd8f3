"""The colour model of a uniformly coloured object: a box in OpenCV's HSV space.

Colour space: OpenCV's 8-bit HSV (``cv2.COLOR_RGB2HSV``): H in [0, 180) (degrees / 2),
S and V in [0, 255]. A range whose lower hue is above its upper hue wraps through red
(e.g. H from 170 to 10). This is the space users already write ``cv2.inRange`` bounds in, and
it keeps an object's pixels together under shading: shading moves V, much less H and S.

A model is either given (``<object>.color_range`` = [h_lo, s_lo, v_lo, h_hi, s_hi, v_hi]) or
learned from the pixels inside the initial contour (:func:`learn_hsv_range`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from grasp_common.polygons import Points


@dataclass(frozen=True)
class HsvRange:
    """Inclusive HSV bounds; hue wraps when ``lower[0] > upper[0]``."""

    lower: tuple[int, int, int]
    upper: tuple[int, int, int]

    @classmethod
    def from_list(cls, values) -> HsvRange:
        """From [h_lo, s_lo, v_lo, h_hi, s_hi, v_hi]; raises ValueError when out of range."""
        numbers = [float(v) for v in values]
        if len(numbers) != 6:
            raise ValueError(
                f'a colour range has 6 numbers (h, s, v low then high), got {len(numbers)}'
            )
        if not all(np.isfinite(numbers)):
            raise ValueError('colour range has NaN or infinite values')
        lower, upper = [round(v) for v in numbers[:3]], [round(v) for v in numbers[3:]]
        for name, lo, hi, top in (('h', lower[0], upper[0], 179), ('s', lower[1], upper[1], 255),
                                  ('v', lower[2], upper[2], 255)):
            if not (0 <= lo <= top and 0 <= hi <= top):
                raise ValueError(
                    f'colour range {name} bounds must lie in [0, {top}], got {lo}, {hi}'
                )
            if name != 'h' and lo > hi:
                raise ValueError(f'colour range {name} low {lo} is above high {hi}')
        return cls((lower[0], lower[1], lower[2]), (upper[0], upper[1], upper[2]))

    def as_list(self) -> list[int]:
        return [*self.lower, *self.upper]

    def mask(self, hsv: np.ndarray) -> np.ndarray:
        """uint8 mask (255 = object colour) of an HSV image."""
        lo, hi = np.array(self.lower, np.uint8), np.array(self.upper, np.uint8)
        if lo[0] <= hi[0]:
            return cv2.inRange(hsv, lo, hi)
        # Hue wraps: H in [lo, 179] or [0, hi] is every hue of 0-179 but the gap (hi, lo).
        # One 3-channel inRange over all hues minus the gap found on the hue plane alone
        # (255 - 255 saturates to 0; an empty gap, lo = hi + 1, is an inRange with lower >
        # upper: all 0) takes 0.85 of the time of two 3-channel inRange calls and their OR.
        every_hue = cv2.inRange(hsv, np.array([0, lo[1], lo[2]], np.uint8),
                                np.array([179, hi[1], hi[2]], np.uint8))
        gap = cv2.inRange(cv2.extractChannel(hsv, 0), int(hi[0]) + 1, int(lo[0]) - 1)
        return cv2.subtract(every_hue, gap, dst=every_hue)


def polygon_mask(shape: tuple[int, int], polygon: Points, offset=(0, 0)) -> np.ndarray:
    """uint8 mask (255 inside) of ``polygon`` rasterised on an image of ``shape`` (h, w)."""
    mask = np.zeros(shape, np.uint8)
    shifted = np.round((polygon - np.asarray(offset, float)) * 16).astype(np.int32)
    cv2.fillPoly(mask, [shifted], 255, lineType=cv2.LINE_8, shift=4)
    return mask


def learn_hsv_range(
    rgb: np.ndarray,
    polygon: Points,
    hue_margin: float = 4.0,
    saturation_margin: float = 40.0,
    value_margin: float = 60.0,
    grey_saturation: float = 40.0,
    erode_px: int = 2,
) -> HsvRange:
    """Learn an object's HSV box from the pixels inside its initial contour.

    The 5th–95th percentiles of the object's hue (taken around its circular mean) and the
    10th percentiles of its S and V, widened by the margins; brighter and more saturated than
    seen is still the object, so the upper S and V bounds are open. Greyish pixels (S below
    ``grey_saturation``) and pixels far from the dominant hue are left out: a hand-placed
    contour catches some background. A greyish object (most pixels below
    ``grey_saturation``) has no reliable hue: its range spans every hue and is closed above
    in S instead.
    Raises ValueError when the contour holds no pixels.
    """
    h, w = rgb.shape[:2]
    x0, y0 = np.floor(polygon.min(axis=0)).astype(int)
    x1, y1 = np.ceil(polygon.max(axis=0)).astype(int) + 1
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    if x1 <= x0 or y1 <= y0:
        raise ValueError('the initial contour lies outside the image')
    inside = polygon_mask((y1 - y0, x1 - x0), polygon, (x0, y0))
    if erode_px > 0:
        eroded = cv2.erode(inside, np.ones((2 * erode_px + 1,) * 2, np.uint8))
        if np.count_nonzero(eroded) >= 20:
            inside = eroded
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb[y0:y1, x0:x1]), cv2.COLOR_RGB2HSV)
    pixels = hsv[inside > 0].astype(np.float64)
    if len(pixels) < 5:
        raise ValueError(
            f'the initial contour holds {len(pixels)} pixels: too few to learn a colour'
        )
    hue, sat, val = pixels[:, 0], pixels[:, 1], pixels[:, 2]
    coloured = sat >= grey_saturation
    if coloured.mean() < 0.5:
        v_floor = int(np.clip(np.percentile(val, 2) - value_margin, 0, 255))
        s_top = int(np.clip(np.percentile(sat, 98) + saturation_margin, 0, 255))
        return HsvRange((0, 0, v_floor), (179, s_top, 255))
    hue, sat, val = hue[coloured], sat[coloured], val[coloured]
    angle = hue * (np.pi / 90.0)
    mean = np.degrees(np.arctan2(np.sin(angle).mean(), np.cos(angle).mean())) / 2.0
    deviation = (hue - mean + 90.0) % 180.0 - 90.0
    # A hand-placed contour also catches some background: keep the dominant hue only.
    dominant = np.abs(deviation) <= max(3.0 * np.median(np.abs(deviation)), hue_margin)
    if dominant.sum() >= 5:
        deviation, sat, val = deviation[dominant], sat[dominant], val[dominant]
    # Low percentiles, not minima: specular spots (low S) and deep shadows (low V) of a real
    # object are a few per cent of its pixels, and taking them in would take in half the scene.
    s_floor = int(np.clip(np.percentile(sat, 10) - saturation_margin, 0, 255))
    v_floor = int(np.clip(np.percentile(val, 10) - value_margin, 0, 255))
    d_lo, d_hi = np.percentile(deviation, [5, 95])
    h_lo = round(mean + d_lo - hue_margin) % 180
    h_hi = round(mean + d_hi + hue_margin) % 180
    if d_hi - d_lo + 2 * hue_margin >= 179:
        h_lo, h_hi = 0, 179
    return HsvRange((h_lo, s_floor, v_floor), (h_hi, 255, 255))
