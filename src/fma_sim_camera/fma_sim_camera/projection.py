"""The side camera: world plane (metres) to image (pixels), and its pinhole intrinsics.

World frame: X to the right, Y up, D (depth) towards the camera, origin at the image centre.
The camera looks along −D from ``distance`` away, far enough that the projection is
orthographic with ``pixels_per_metre`` (a weak-perspective camera): a finger that bends
out of the image plane keeps its X and Y, so it looks shorter. The pinhole matrix K that
goes with it has the focal length f = pixels_per_metre · distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Projection:
    width: int
    height: int
    pixels_per_metre: float
    distance: float = 0.16

    @property
    def center(self) -> tuple[float, float]:
        """Principal point: the image centre, in pixel coordinates of pixel centres."""
        return (0.5 * (self.width - 1), 0.5 * (self.height - 1))

    @property
    def focal_length_px(self) -> float:
        return self.pixels_per_metre * self.distance

    def to_pixels(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """World (X, Y) in metres → (x, y) pixels, y down; broadcasts; shape (..., 2)."""
        cx, cy = self.center
        return np.stack(
            (cx + self.pixels_per_metre * np.asarray(x, dtype=float),
             cy - self.pixels_per_metre * np.asarray(y, dtype=float)),
            axis=-1,
        )

    def metres(self, pixels: float) -> float:
        """A length in pixels as metres in the world plane."""
        return pixels / self.pixels_per_metre

    def pixels(self, metres: float) -> float:
        """A length in metres as pixels."""
        return metres * self.pixels_per_metre

    def intrinsics(self) -> np.ndarray:
        """The 3×3 pinhole matrix K."""
        f = self.focal_length_px
        cx, cy = self.center
        return np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])

    def scaled_to(self, width: int, height: int) -> Projection:
        """The same view rendered at another size (scale by the smaller ratio, keep centre)."""
        ratio = min(width / self.width, height / self.height)
        return Projection(width, height, self.pixels_per_metre * ratio, self.distance)


def default_intrinsics(width: int, height: int) -> np.ndarray:
    """A plausible K for an uncalibrated camera: f = image width (about 53° across)."""
    f = float(width)
    return np.array([[f, 0.0, 0.5 * (width - 1)], [0.0, f, 0.5 * (height - 1)],
                     [0.0, 0.0, 1.0]])
