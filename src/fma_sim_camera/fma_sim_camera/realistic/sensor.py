"""The camera after the lens: vignetting, defocus, exposure, shot and read noise, JPEG.

A pixel that collects signal S (in output units, 0..255 at full well) has noise of variance
σ² = σ_read² + g_shot · S: Poisson (shot) noise grows with the signal, read noise does not
(the standard CCD/CMOS model, e.g. EMVA 1288). Vignetting darkens towards the corners as
1 − v · (r / r_corner)² (a cos⁴-like fall-off); defocus is a Gaussian of the lens's blur.
Auto-exposure keeps the frame's mean brightness where the first frame had it, reacting to
changes with a lag, and its target drifts slowly: a real camera's gain is never constant.
"""

from __future__ import annotations

import math

import cv2
import numpy as np


def vignette(width: int, height: int, strength: float) -> np.ndarray:
    """(h, w, 3) float32 gain: 1 at the centre, 1 − ``strength`` in the corners."""
    xs = (np.arange(width, dtype=np.float32) - 0.5 * (width - 1)) / (0.5 * width)
    ys = (np.arange(height, dtype=np.float32) - 0.5 * (height - 1)) / (0.5 * height)
    radius2 = (xs[None, :] ** 2 + ys[:, None] ** 2) / 2.0
    gain = np.float32(1.0) - np.float32(strength) * radius2
    return np.ascontiguousarray(np.repeat(gain[:, :, None], 3, axis=2), dtype=np.float32)


def defocus(image: np.ndarray, sigma: float) -> np.ndarray:
    """The image through a lens slightly out of focus (Gaussian point spread).

    The kernel reaches 3σ (OpenCV's own choice for float images is 4σ: at σ = 0.6 px, 7 taps
    where the outer two weigh 2.5·10⁻⁶; five taps blur the window in two thirds of the time).
    """
    if sigma <= 0.0:
        return image
    size = 2 * math.ceil(3.0 * sigma) + 1
    return cv2.GaussianBlur(image, (size, size), sigma, borderType=cv2.BORDER_REFLECT)


def motion_kernel(displacement: np.ndarray) -> np.ndarray | None:
    """A line kernel that smears by ``displacement`` (px) centred on zero, or None if < ½ px."""
    length = float(np.hypot(*displacement))
    if length < 0.5:
        return None
    size = 2 * math.ceil(0.5 * length) + 3
    kernel = np.zeros((size, size), dtype=np.float32)
    centre = 0.5 * (size - 1)
    steps = max(math.ceil(length * 4), 2)
    for t in np.linspace(-0.5, 0.5, steps):
        # Bilinear splat of each point of the path.
        x, y = centre + t * displacement[0], centre + t * displacement[1]
        ix, iy = math.floor(x), math.floor(y)
        fx, fy = x - ix, y - iy
        kernel[iy, ix] += (1 - fx) * (1 - fy)
        kernel[iy, ix + 1] += fx * (1 - fy)
        kernel[iy + 1, ix] += (1 - fx) * fy
        kernel[iy + 1, ix + 1] += fx * fy
    return kernel / kernel.sum()


class AutoExposure:
    """The camera's gain, keeping the mean brightness near a slowly drifting target."""

    def __init__(self, drift: float, period_s: float = 17.0, rate: float = 0.15) -> None:
        self.drift = drift
        self.period_s = period_s
        self.rate = rate
        self.gain = 1.0
        self._reference: float | None = None

    def update(self, mean_brightness: float, time: float) -> None:
        """Adjust the gain after a frame whose mean output was ``mean_brightness``."""
        if self._reference is None:
            self._reference = max(mean_brightness, 1.0)
            return
        target = self._reference * (1.0 + self.drift * math.sin(2.0 * math.pi * time
                                                                 / self.period_s))
        error = target / max(mean_brightness, 1.0)
        self.gain = min(max(self.gain * error ** self.rate, 0.5), 2.0)


def noise_sigma(radiance: np.ndarray, read_noise: float, shot_noise: float,
                out: np.ndarray | None = None) -> np.ndarray:
    """σ = √(σ_read² + g_shot · radiance) per pixel and channel, at unit gain, into ``out``
    if given (of the radiance's shape; it may be a view)."""
    variance = cv2.addWeighted(radiance, shot_noise, radiance, 0.0, read_noise ** 2)
    cv2.max(variance, 0.0, dst=variance)
    return cv2.sqrt(variance, dst=variance if out is None else out)


#: Rows of the frame the sensor works through at a time: a band's scaled noise (460 KB at
#: 640 px) stays in the core's cache between the two passes over it.
SENSOR_BAND_ROWS = 60


def sensor_output(radiance: np.ndarray, gain: float, noise: np.ndarray, sigma: np.ndarray,
                  out: np.ndarray) -> np.ndarray:
    """``gain · radiance`` plus its noise, rounded to uint8 into ``out`` (all (h, w, 3)).

    ``noise`` is unit Gaussian, ``sigma`` the noise's σ at unit gain (:func:`noise_sigma`).
    At gain g the σ is taken as √g · σ (exact for shot noise; read noise is amplified by g,
    within a few per cent of √g for the gains auto-exposure reaches here, 0.9–1.1).
    """
    root_gain = math.sqrt(max(gain, 0.0))
    rows = radiance.shape[0]
    scaled = np.empty((min(SENSOR_BAND_ROWS, rows), *radiance.shape[1:]), dtype=np.float32)
    for top in range(0, rows, SENSOR_BAND_ROWS):
        band = slice(top, min(top + SENSOR_BAND_ROWS, rows))
        part = scaled[:band.stop - top]
        cv2.multiply(noise[band], sigma[band], dst=part, scale=root_gain)
        cv2.addWeighted(radiance[band], gain, part, 1.0, 0.0, dst=out[band], dtype=cv2.CV_8U)
    return out


def jpeg_roundtrip(image: np.ndarray, quality: int) -> np.ndarray:
    """The image after JPEG compression at ``quality`` (1–100), as a camera's encoder does."""
    bgr = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)  # the encoder's luma weights are BGR's
    ok, data = cv2.imencode('.jpg', bgr, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError('JPEG encoding failed')
    decoded = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if decoded is None:
        raise RuntimeError('JPEG decoding failed')
    return cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)
