"""A discriminative colour model per object: what the object looks like *against its surroundings*.

The paper's object model is one HSV box learned inside the first contour; it knows nothing
of the background, so wherever a background pixel falls in the box the balloon pushes out.
Here, after Bibby & Reid ("Robust Real-Time Visual Tracking using Pixel-Wise Posteriors",
ECCV 2008, equations 3–5), each object keeps two colour histograms, of its own pixels and of
its surroundings, and every pixel near the snake gets its posterior

    P(object | c) = H_o(c) / (H_o(c) + H_b(c))                                    (1)

with H_o and H_b normalised to sum 1 (equal priors: a contour's pixels are as likely to be
either). The surroundings are the band just outside the contour, where the snake may leak,
and the rest of the region of interest, each with half the weight. Colours are binned in
HSV, 16 bins a channel (compared on the development videos with RGB, YCrCb, Lab and 8–32
bins by bench/colour_spaces.py: see docs/snake_algorithm.md).

The histograms follow slow changes of light (:meth:`HistogramAppearance.updated`): a
running average, learned only from confident pixels (none near the contour), at a rate that
is a parameter, and never from pixels that another tracked object claims (``exclude``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import cast

import cv2
import numpy as np

from grasp_common.polygons import Points, object_size
from grasp_vision_snakes.algorithm.colour_model import polygon_mask

#: Bins per channel (H, S, V; OpenCV's full-range hue, 0–255).
BINS = (16, 16, 16)
_RANGES = [0, 256, 0, 256, 0, 256]
#: Posterior (× 255) above which a pixel is object-like: strictly more likely the object's
#: than the surroundings' (a colour seen in neither histogram has 128, one half: unknown).
OBJECT_LIKE = 128
#: The brightness back-off (:func:`brightness_backoff`) fills unseen bins of this saturation
#: bin and above only (2 of 16: S ≥ 32 of 255).
BACKOFF_MIN_SATURATION_BIN = 2
#: Objects larger than this (px, √ of the bounding box) learn from a half-size image.
SAMPLE_DETAIL_PX = 80.0
#: Pseudo-count added to every bin of both histograms (as a share of the total): a colour
#: seen in neither gets P = 0.5, unknown, instead of 0/0.
_PRIOR = 1e-4


def to_model_space(rgb: np.ndarray) -> np.ndarray:
    """The colour space the histograms are binned in (HSV, hue 0–255), from uint8 RGB."""
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)


def _histogram(image: np.ndarray, mask: np.ndarray | None) -> np.ndarray:
    """(bins) float32 histogram of the pixels of ``image`` (model space) where ``mask`` > 0."""
    return cv2.calcHist([image], [0, 1, 2], mask, list(BINS), _RANGES)


def _normalised(histogram: np.ndarray) -> np.ndarray:
    total = float(histogram.sum())
    return histogram / total if total > 0 else histogram


@dataclass(frozen=True)
class AppearanceSamples:
    """The pixels to learn from around a contour, as masks of one region of the image."""

    inside: np.ndarray  # uint8 masks (255 = used), of the region
    band: np.ndarray
    rest: np.ndarray


def sample_masks(
    shape: tuple[int, int], polygon: Points, offset: tuple[float, float],
    inner_px: int, band_px: int, exclude: np.ndarray | None = None,
) -> AppearanceSamples:
    """Masks of a region of ``shape`` (h, w) at ``offset`` in the image: the contour's
    inside shrunk by ``inner_px`` (pixels sure to be the object), the band from ``inner_px``
    to ``inner_px + band_px`` outside it, and the rest of the region beyond the band. Where
    ``exclude`` (uint8, 255 = another object's pixel) is set, no mask takes the pixel.
    """
    inside = polygon_mask(shape, polygon, offset)
    # Distances to the contour, inside and outside (a distance transform costs the same
    # whatever the band's width; a dilation by a large disc did not: 80 ms a frame).
    outside_distance = cv2.distanceTransform(cv2.bitwise_not(inside), cv2.DIST_L2, 3)
    inside_distance = cv2.distanceTransform(inside, cv2.DIST_L2, 3)
    inside_core: np.ndarray = np.where(inside_distance > inner_px, 255, 0).astype(np.uint8)
    if cv2.countNonZero(inside_core) < 20:  # a thin object: keep what there is
        inside_core = inside
    band: np.ndarray = np.where(
        (outside_distance > inner_px) & (outside_distance <= inner_px + band_px), 255, 0
    ).astype(np.uint8)
    rest: np.ndarray = np.where(outside_distance > inner_px + band_px, 255, 0).astype(np.uint8)
    if exclude is not None:
        keep = cv2.bitwise_not(exclude)
        inside_core, band, rest = (cv2.bitwise_and(m, keep) for m in (inside_core, band, rest))
    return AppearanceSamples(inside_core, band, rest)


@dataclass(frozen=True)
class HistogramAppearance:
    """Object and surroundings colour histograms (normalised) and the posterior they give."""

    object_histogram: np.ndarray  # float32 (BINS), sums to 1
    background_histogram: np.ndarray  # float32 (BINS), sums to 1

    @classmethod
    def learn(cls, rgb: np.ndarray, polygon: Points, margin_px: int = 24,
              exclude: np.ndarray | None = None) -> HistogramAppearance:
        """Learn both histograms on a frame from the object's contour.

        The region is the contour's bounding box grown by ``margin_px`` and by a quarter of
        the object's size (the surroundings the snake will see); the band outside the
        contour is a sixth of the object's size, at least 3 px.
        Raises ValueError when the contour holds too few pixels or lies off the image.
        """
        image, samples = _samples(rgb, polygon, margin_px, exclude)
        if cv2.countNonZero(samples.inside) < 5:
            raise ValueError('the contour holds too few pixels to learn a colour model')
        inside = _normalised(_histogram(image, samples.inside))
        return cls(inside, _background(image, samples, inside))

    def posterior(self, rgb: np.ndarray) -> np.ndarray:
        """(H, W) uint8 P(object | colour) × 255 of every pixel of an RGB image, equation (1)."""
        return posterior_map(to_model_space(rgb), self._posterior_table)

    @cached_property
    def _posterior_table(self) -> np.ndarray:
        """(BINS) float32 equation (1) for every bin (computed once: the model is frozen).

        A colour seen in neither histogram takes the posterior of its own hue and saturation
        at the nearest brightness that was seen (:func:`brightness_backoff`): the shaded rim
        of a round part, or a shadow on it, is the object's colour darkened.
        """
        o, b = brightness_backoff(self.object_histogram, self.background_histogram)
        o = o + _PRIOR
        b = b + _PRIOR
        return (o / (o + b)).astype(np.float32)

    def updated(self, rgb: np.ndarray, polygon: Points, rate: float, margin_px: int = 24,
                exclude: np.ndarray | None = None) -> HistogramAppearance:
        """The model after one frame of slow adaptation: H ← (1 − rate)·H + rate·H_frame.

        Only confident pixels teach it, as when learning: none within a twelfth of the
        object's size of the contour on either side (the inside shrunk by it, the band starting
        that far out), where a snake a little off its outline would mix the two. The tracker
        updates only on frames it judged OK, and a frame whose inside looks less like the
        object than like the background (a leaked or occluded snake) teaches nothing.
        (On the development set, shrinking the inside twice as deep lowered the mean J from
        0.722 to 0.693; that and leaving the band out of the surroundings, to 0.706.)
        """
        if rate <= 0:
            return self
        image, samples = _samples(rgb, polygon, margin_px, exclude)
        if cv2.countNonZero(samples.inside) < 20:
            return self
        inside = _normalised(_histogram(image, samples.inside))
        table = self._posterior_table
        if float((inside * table).sum()) < 0.5:  # the inside is not the object any more
            return self
        background = _background(image, samples, inside)
        return HistogramAppearance(
            ((1 - rate) * self.object_histogram + rate * inside).astype(np.float32),
            ((1 - rate) * self.background_histogram + rate * background).astype(np.float32),
        )

    def separability(self) -> float:
        """How well the colours tell object from surroundings: 1 − the Bhattacharyya
        coefficient of the two histograms (0: the same colours, 1: no colour in common)."""
        return float(1.0 - np.sqrt(self.object_histogram * self.background_histogram).sum())


def brightness_backoff(object_histogram: np.ndarray, background_histogram: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Both histograms with their empty bins (a colour seen in neither) filled from the bins
    of the same hue and saturation at other brightnesses, each weighing half as much as one a
    value bin nearer: P of an unseen colour is that of its chromaticity at the nearest seen
    brightness. HSV's hue and saturation do not change when a colour is uniformly darkened
    or brightened (V scales), so a shadow on an object, or the shading of its rim away from
    the light, keeps the object's posterior instead of one half ("unknown", not object-like).
    Bins either histogram has seen keep their values, and so do greyish ones (saturation
    below ``BACKOFF_MIN_SATURATION_BIN``)."""
    o = np.asarray(object_histogram, np.float64)
    b = np.asarray(background_histogram, np.float64)
    unseen = (o + b) <= 0
    # Only colours with a chromaticity: a grey's hue is noise, and between greys brightness
    # is all there is to tell them apart.
    unseen[:, :BACKOFF_MIN_SATURATION_BIN] = False
    if not unseen.any():
        return object_histogram, background_histogram
    values = BINS[2]
    # weights[v, v'] = ½^|v − v'|, zero on the diagonal (an unseen bin has nothing there).
    distance = np.abs(np.arange(values)[:, None] - np.arange(values)[None])
    weights = np.where(distance > 0, 0.5 ** distance, 0.0)
    filled_o = np.where(unseen, o @ weights, o)
    filled_b = np.where(unseen, b @ weights, b)
    return filled_o.astype(np.float32), filled_b.astype(np.float32)


def smoothed(posterior: np.ndarray) -> np.ndarray:
    """A posterior map under a 5 × 5 Gaussian (σ 1): single noisy pixels stop counting."""
    return cv2.GaussianBlur(posterior, (5, 5), 1.0)


def object_like(posterior: np.ndarray) -> np.ndarray:
    """uint8 mask (255 = object-like, P > ½) of a (smoothed) posterior map."""
    return cv2.threshold(posterior, OBJECT_LIKE, 255, cv2.THRESH_BINARY)[1]


def posterior_map(model_image: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(H, W) uint8: ``table`` (BINS, values in [0, 1]) × 255 looked up at every pixel's bin.

    What ``cv2.calcBackProject`` is meant to do; OpenCV 5.1's answered 0.5 everywhere for
    these tables (a constant map, seen on the development videos), so the flat bin index is
    built from three 8-bit look-ups (``cv2.LUT`` into 16 bits, 2.7× numpy's fancy indexing).
    """
    steps = _bin_tables()
    channels = cv2.split(model_image)
    flat = cv2.add(cv2.LUT(channels[0], steps[0]), cv2.LUT(channels[1], steps[1]))
    flat = cv2.add(flat, cv2.LUT(channels[2], steps[2]), dst=flat)
    # flat is uint16; OpenCV's stubs type every result as an integer-or-floating array.
    return _scaled(table).take(flat)  # type: ignore[arg-type]


def _bin_tables() -> list[np.ndarray]:
    """For each channel, value (0–255) → its bin's share of the flat bin index (uint16)."""
    cached = _BIN_TABLES.get(BINS)
    if cached is None:
        strides = (BINS[1] * BINS[2], BINS[2], 1)
        cached = [((np.arange(256) * bins) // 256 * stride).astype(np.uint16).reshape(256, 1)
                  for bins, stride in zip(BINS, strides, strict=True)]
        _BIN_TABLES[BINS] = cached
    return cached


_BIN_TABLES: dict[tuple[int, int, int], list[np.ndarray]] = {}


def _scaled(table: np.ndarray) -> np.ndarray:
    return np.rint(table.ravel() * 255.0).astype(np.uint8)


def _samples(rgb: np.ndarray, polygon: Points, margin_px: int,
             exclude: np.ndarray | None) -> tuple[np.ndarray, AppearanceSamples]:
    """The region to learn from (in model space) and its sample masks."""
    height, width = rgb.shape[:2]
    low, high = polygon.min(axis=0), polygon.max(axis=0)
    size = object_size(polygon)
    grow = int(margin_px + size / 4)
    x0, y0 = (max(int(np.floor(v)) - grow, 0) for v in low)
    x1, y1 = min(int(np.ceil(high[0])) + grow + 1, width), min(int(np.ceil(high[1])) + grow + 1,
                                                                height)
    if x1 <= x0 or y1 <= y0:
        raise ValueError('the contour lies outside the image')
    crop = np.ascontiguousarray(rgb[y0:y1, x0:x1])
    cut = None if exclude is None else exclude[y0:y1, x0:x1]
    # A large object's colours are as well known from every other pixel: a histogram of the
    # region at half size costs a quarter (and its pixels are a little less noisy).
    scale = 0.5 if size > SAMPLE_DETAIL_PX else 1.0
    if scale != 1.0:
        crop = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        if cut is not None:
            cut = cv2.resize(cut, (crop.shape[1], crop.shape[0]),
                             interpolation=cv2.INTER_NEAREST)
    inner = max(2, int(scale * size / 12))
    band = max(3, int(scale * size / 6))
    samples = sample_masks(crop.shape[:2], polygon * scale, (x0 * scale, y0 * scale), inner,
                           band, cut)
    return to_model_space(crop), samples


def _background(image: np.ndarray, samples: AppearanceSamples,
                inside: np.ndarray) -> np.ndarray:
    """The surroundings' histogram: band and rest, half the weight each (the one there is,
    when the other is empty; the object's own, flattened, when both are)."""
    parts = [_normalised(_histogram(image, m)) for m in (samples.band, samples.rest)
             if cv2.countNonZero(m) > 0]
    if not parts:
        return np.full_like(inside, 1.0 / inside.size)
    # parts is not empty: sum() gives an array, not its start value 0.
    return (cast(np.ndarray, sum(parts)) / len(parts)).astype(np.float32)
