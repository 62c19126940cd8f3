"""The camera image of the scene: anti-aliased shapes, shading, blur, lighting and noise.

Deterministic: the noise of frame n is drawn from a generator seeded with (seed, n), and
the lighting drift is a function of simulated time, so the same scenario, seed and inputs
give the same frames bit for bit, whatever the wall clock did.

Shading only darkens a shape towards one corner (its value, not its hue), so every object
keeps one hue for a colour tracker.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import cv2
import numpy as np

from fma_sim_camera.scenario import Color, RenderSpec

#: Sub-pixel bits of the polygon vertices handed to OpenCV.
_SHIFT = 4
#: Noise samples thrown away after seeding OpenCV's generator.
_DISCARDED = 16


@dataclass(frozen=True)
class Layer:
    """One filled polygon, drawn over what is below it."""

    polygon: np.ndarray  # (N, 2) pixels, x right, y down
    color: Color
    shaded: bool = True


class Renderer:
    def __init__(self, spec: RenderSpec, width: int, height: int, seed: int = 0) -> None:
        self.spec = spec
        self.width = width
        self.height = height
        self.seed = seed
        top = np.asarray(spec.background_top, dtype=np.float32)
        bottom = np.asarray(spec.background_bottom, dtype=np.float32)
        ramp = np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None, None]
        row = top[None, None, :] * (1.0 - ramp) + bottom[None, None, :] * ramp
        self._background = np.ascontiguousarray(np.broadcast_to(row, (height, width, 3)))
        self._noise_buffer = np.empty((1, height * width * 3 + _DISCARDED), dtype=np.float32)

    def render(self, layers: Sequence[Layer], time: float, frame_index: int) -> np.ndarray:
        """An (H, W, 3) uint8 RGB image of ``layers`` (first drawn first).

        Composited in float, blurred, then noise added and rounded to 8 bits with saturation.
        """
        image = self._background.copy()
        for layer in layers:
            self._draw(image, layer)
        if self.spec.lighting_drift > 0.0:
            gain = 1.0 + self.spec.lighting_drift * math.sin(
                2.0 * math.pi * time / self.spec.drift_period)
            image *= np.float32(gain)
        if self.spec.blur_sigma > 0.0:
            image = cv2.GaussianBlur(image, (0, 0), self.spec.blur_sigma)
        if self.spec.noise_std > 0.0:
            image = cv2.add(image, self._noise(frame_index), dtype=cv2.CV_8U)
        else:
            image = cv2.add(image, np.zeros_like(image), dtype=cv2.CV_8U)  # rounds, saturates
        return image

    def _noise(self, frame_index: int) -> np.ndarray:
        """Gaussian sensor noise of frame ``frame_index``: a function of (seed, index) only.

        OpenCV's generator (several times faster than numpy's here), seeded per frame; the
        first draws after seeding are discarded because they come out near zero.
        """
        state = np.random.SeedSequence([self.seed, frame_index]).generate_state(1)[0]
        cv2.setRNGSeed(int(state) & 0x7FFFFFFF)
        cv2.randn(self._noise_buffer, 0.0, float(self.spec.noise_std))
        return self._noise_buffer.reshape(-1)[_DISCARDED:].reshape(self.height, self.width, 3)

    def _draw(self, image: np.ndarray, layer: Layer) -> None:
        polygon = np.asarray(layer.polygon, dtype=float)
        x0 = max(math.floor(polygon[:, 0].min()) - 1, 0)
        y0 = max(math.floor(polygon[:, 1].min()) - 1, 0)
        x1 = min(math.ceil(polygon[:, 0].max()) + 2, self.width)
        y1 = min(math.ceil(polygon[:, 1].max()) + 2, self.height)
        if x1 <= x0 or y1 <= y0:
            return
        mask = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
        points = np.round((polygon - (x0, y0)) * (1 << _SHIFT)).astype(np.int32)
        cv2.fillPoly(mask, [points], 255, lineType=cv2.LINE_AA, shift=_SHIFT)
        alpha = mask.astype(np.float32)[..., None] * np.float32(1.0 / 255.0)
        color = np.asarray(layer.color, dtype=np.float32)
        if layer.shaded and self.spec.shading > 0.0:
            # Light from the top left: darker towards the shape's bottom right.
            bx0, by0 = polygon[:, 0].min(), polygon[:, 1].min()
            span_x = max(polygon[:, 0].max() - bx0, 1.0)
            span_y = max(polygon[:, 1].max() - by0, 1.0)
            xs = (np.arange(x0, x1, dtype=np.float32) - bx0) / span_x
            ys = (np.arange(y0, y1, dtype=np.float32) - by0) / span_y
            ramp = np.clip(0.5 * np.add.outer(ys, xs), 0.0, 1.0)
            shade = (1.0 - np.float32(self.spec.shading) * ramp)[..., None] * color
        else:
            shade = color[None, None, :]
        region = image[y0:y1, x0:x1]
        region += alpha * (shade - region)
