"""Image features near each snake: edge strength and the object-colour fraction.

Work is done only in a region of interest around each snake (its bounding box plus a search
margin), never on the whole frame, so the cost of a frame grows with the size of the objects
and not with the size of the image. The maps of all snakes are flattened into one buffer so
that every candidate of every snake is looked up with a single ``np.take``.

Edge strength (the paper's |∂x| + |∂y| of the Sobel gradient), colour-aware: the Sobel
gradient of each of the R, G and B channels, |∂x| + |∂y| per channel, and the largest of the
three. An edge between two colours of equal brightness (a red finger on a green bolt) is as
strong as a brightness edge, which a gray-level gradient would miss.

With a :class:`~grasp_vision_snakes.algorithm.appearance.HistogramAppearance` instead of an HSV
box, the object mask is where the object's posterior P(object | colour), lightly smoothed,
exceeds one half (a positive log-ratio), and pixels that another tracked object covers
(``exclude``) are never this object's. The edge term then favours edges *between object-like and
background-like regions*: the image's brightness edge where the posterior changes across
it, √(edge · posterior edge), so that texture inside the object or inside the background,
where the posterior is flat, no longer holds the snake.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import cv2
import numpy as np

from grasp_vision_snakes.algorithm.appearance import HistogramAppearance, object_like, smoothed
from grasp_vision_snakes.algorithm.colour_model import HsvRange

#: What a snake's object looks like: the paper's HSV box, or colour histograms.
Appearance = HsvRange | HistogramAppearance


@dataclass(frozen=True)
class Region:
    """A rectangle of the image: x0 ≤ x < x1, y0 ≤ y < y1."""

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def width(self) -> int:
        return self.x1 - self.x0

    @property
    def height(self) -> int:
        return self.y1 - self.y0

    @classmethod
    def around(cls, points: np.ndarray, margin: int, image_shape: tuple[int, ...]) -> Region:
        """The bounding box of ``points`` grown by ``margin``, clipped to the image."""
        h, w = image_shape[:2]
        x0, y0 = np.floor(points.min(axis=0)).astype(int) - margin
        x1, y1 = np.ceil(points.max(axis=0)).astype(int) + margin + 1
        # Never empty, even for points wholly outside the image (plain ints: np.clip's
        # wrapper costs more than the rest of this on four numbers).
        x0, y0 = min(max(int(x0), 0), w - 1), min(max(int(y0), 0), h - 1)
        return cls(x0, y0, min(max(int(x1), x0 + 1), w), min(max(int(y1), y0 + 1), h))


def edge_strength(rgb: np.ndarray, blur_sigma: float = 0.0) -> np.ndarray:
    """max over the channels of |∂x| + |∂y| (3×3 Sobel), int16, same height and width.

    The values stay below 2·4·255 = 2040, so int16 holds them; OpenCV's per-channel
    max is much faster than numpy's reduction over a last axis of 3.
    """
    return _edge_strength_in(rgb, None, blur_sigma)


def _edge_strength_in(image: np.ndarray, inner: tuple[slice, slice] | None,
                      blur_sigma: float) -> np.ndarray:
    """``edge_strength(image, blur_sigma)[inner]`` (None: all), the Sobel on ``inner`` + 1 px.

    The Sobel of a pixel reads its 8 neighbours only, so those of ``inner`` are all in the
    grown view, or, where the view is cut by the image's edge, mirrored there as on the
    whole image: the same values, without the gradient of the border the caller drops.
    The blur stays on the whole image: on a smaller view it was no faster (OpenCV's SIMD
    rows make its cost depend on the row's length more than on the pixel count).
    """
    if blur_sigma > 0:
        size = 2 * int(np.ceil(2 * blur_sigma)) + 1
        image = cv2.GaussianBlur(image, (size, size), blur_sigma)
    view, keep = image, (slice(None), slice(None))
    if inner is not None:
        rows, cols = inner
        top, left = max(rows.start - 1, 0), max(cols.start - 1, 0)
        view = image[top:rows.stop + 1, left:cols.stop + 1]
        keep = (slice(rows.start - top, rows.stop - top),
                slice(cols.start - left, cols.stop - left))
    gx = cv2.Sobel(view, cv2.CV_16S, 1, 0, ksize=3)
    gy = cv2.Sobel(view, cv2.CV_16S, 0, 1, ksize=3)
    # In place (dst=): every fresh 16-bit array is memory the cache has not seen (5-7 % of
    # this function's time). The results are still taken: on a one-channel 4×1 image OpenCV
    # reads the 0 as an array and answers with a new float64 array instead.
    # OpenCV takes the scalar 0; its stubs want an array.
    gx = cv2.absdiff(gx, 0, dst=gx)  # type: ignore[call-overload]
    gy = cv2.absdiff(gy, 0, dst=gy)  # type: ignore[call-overload]
    strongest = cv2.add(gx, gy, dst=gx)
    if strongest.ndim == 3:
        channels = cv2.split(strongest)
        strongest = channels[0]
        for channel in channels[1:]:
            cv2.max(strongest, channel, dst=strongest)
    return strongest[keep]


def object_mask(rgb: np.ndarray, colour: HsvRange, closing_px: int = 0) -> np.ndarray:
    """uint8 mask (255 = the object's colour); small holes (specular spots) closed."""
    mask = colour.mask(cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV))
    if closing_px > 0:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * closing_px + 1,) * 2)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)
    return mask


def posterior_mask(
    patch: np.ndarray, model: HistogramAppearance, closing_px: int = 0,
    exclude: np.ndarray | None = None, inner: tuple[slice, slice] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The object mask of ``patch`` from the posterior (255 where P > 1/2, smoothed) and the
    posterior's own edge strength on ``inner`` (|∂x| + |∂y| of P × 255, int16)."""
    posterior = model.posterior(patch)
    if exclude is not None:
        posterior[exclude > 0] = 0
    posterior = smoothed(posterior)
    mask = object_like(posterior)
    if closing_px > 0:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * closing_px + 1,) * 2)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)
    return mask, _edge_strength_in(posterior, inner, 0.0)


@dataclass
class FeatureMaps:
    """Edge strength and object fraction of every snake's region, in one flat buffer."""

    edge: np.ndarray  # (total,) int16 edge strength
    fraction: np.ndarray  # (total,) float32: share of object pixels in the window
    regions: list[Region]
    masks: list[np.ndarray]  # (height, width) uint8 object mask of each region
    offsets: np.ndarray  # (S,) start of each region in the buffers
    widths: np.ndarray  # (S,)
    heights: np.ndarray  # (S,)
    x0: np.ndarray  # (S,)
    y0: np.ndarray  # (S,)

    def flat_index(self, snake: int | np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Buffer index of pixel ``xy`` (..., 2) of snake ``snake`` (broadcast), clamped."""
        width, height = self.widths[snake], self.heights[snake]
        x = np.minimum(np.maximum(np.rint(xy[..., 0]).astype(np.intp) - self.x0[snake], 0),
                       width - 1)
        y = np.minimum(np.maximum(np.rint(xy[..., 1]).astype(np.intp) - self.y0[snake], 0),
                       height - 1)
        return self.offsets[snake] + y * width + x


def compute_feature_maps(
    rgb: np.ndarray,
    regions: list[Region],
    colours: list[Appearance],
    window: int,
    blur_sigma: float = 1.0,
    closing_px: int = 2,
    exclude: list[np.ndarray | None] | None = None,
) -> FeatureMaps:
    """Edge and object-fraction maps of each region (one region and appearance per snake).

    ``rgb`` is an (H, W, 3) uint8 frame.
    Each region is cut with a border of a few pixels so that neither the Sobel kernel nor
    the fraction window sees the cut. ``exclude``: per snake, None or a whole-frame uint8
    mask (255 = another object's pixel), used by the histogram appearance only.
    """
    pad = window // 2 + 2 + int(np.ceil(2 * blur_sigma))
    h, w = rgb.shape[:2]
    edges: list[np.ndarray] = []
    fractions: list[np.ndarray] = []
    masks: list[np.ndarray] = []
    for region, colour in zip(regions, colours, strict=True):
        px0, py0 = max(region.x0 - pad, 0), max(region.y0 - pad, 0)
        px1, py1 = min(region.x1 + pad, w), min(region.y1 + pad, h)
        patch = np.ascontiguousarray(rgb[py0:py1, px0:px1])
        inner = (slice(region.y0 - py0, region.y1 - py0), slice(region.x0 - px0, region.x1 - px0))
        if isinstance(colour, HistogramAppearance):
            claimed = None if exclude is None else exclude[len(masks)]
            cut = None if claimed is None else claimed[py0:py1, px0:px1]
            mask, posterior_edge = posterior_mask(patch, colour, closing_px, cut, inner)
            # The posterior carries the colour: the image's own edge on its brightness is
            # enough (a third of the colour Sobel's cost).
            gray = cv2.cvtColor(patch, cv2.COLOR_RGB2GRAY)
            edge = cv2.multiply(_edge_strength_in(gray, inner, blur_sigma), posterior_edge,
                                dtype=cv2.CV_32F)
            edge = cv2.sqrt(edge).astype(np.int16)
        else:
            edge = _edge_strength_in(patch, inner, blur_sigma)
            mask = object_mask(patch, colour, closing_px)
        edges.append(edge.ravel())
        masks.append(mask[inner])
        fractions.append(_object_fraction(mask, window, inner).ravel())
    if len(regions) == 1:  # one snake, the usual case: nothing to join, no copy
        edge, fraction = edges[0], fractions[0]
    else:
        edge = np.concatenate(edges) if edges else np.zeros(0, np.int16)
        fraction = np.concatenate(fractions) if fractions else np.zeros(0, np.float32)
    offsets = [0]  # the start of each region in the buffers ([0] when there is none)
    for region in regions[:-1]:
        offsets.append(offsets[-1] + region.width * region.height)
    return FeatureMaps(
        edge=edge,
        fraction=fraction,
        regions=list(regions),
        masks=masks,
        offsets=np.array(offsets, dtype=np.intp),
        widths=np.array([r.width for r in regions], dtype=np.intp),
        heights=np.array([r.height for r in regions], dtype=np.intp),
        x0=np.array([r.x0 for r in regions], dtype=np.intp),
        y0=np.array([r.y0 for r in regions], dtype=np.intp),
    )


def _object_fraction(mask: np.ndarray, window: int, inner: tuple[slice, slice]) -> np.ndarray:
    """Share of object pixels in the window × window box around each pixel of ``mask[inner]``.

    ``mask`` holds 0 and 255. By definition the float32
    ``cv2.blur(mask / 255, (window, window), borderType=BORDER_REPLICATE)[inner]``; computed
    instead as the count of object pixels in each box (an 8-bit box sum of the 0/1 mask)
    looked up in a table of the definition's values: the same floats in 2/3 of the time.
    """
    if window * window > 255:  # the count would not fit 8 bits: the definition itself
        return cv2.blur(mask.astype(np.float32) / 255.0, (window, window),
                        borderType=cv2.BORDER_REPLICATE)[inner]
    # numpy's & 1, not cv2.bitwise_and(mask, 1): OpenCV takes the 1 for a 4×1 array when the
    # mask is 1×1 or 4×1.
    counts = cv2.boxFilter(mask & 1, -1, (window, window), normalize=False,
                           borderType=cv2.BORDER_REPLICATE)
    return cv2.LUT(counts[inner], _fraction_table(window))  # contiguous: ravel() copies nothing


@cache
def _fraction_table(window: int) -> np.ndarray:
    """float32 table: object pixels in the box (0 … window²) -> the definition's fraction.

    Each entry is what cv2.blur gives for a box holding that many object pixels, so the table
    holds the definition's floats to the last bit (k / window² rounded to float32).
    """
    table = np.zeros(256, np.float32)
    for count in range(window * window + 1):
        box = (np.arange(window * window) < count).astype(np.float32).reshape(window, window)
        table[count] = cv2.blur(box, (window, window),
                                borderType=cv2.BORDER_REPLICATE)[window // 2, window // 2]
    return table
