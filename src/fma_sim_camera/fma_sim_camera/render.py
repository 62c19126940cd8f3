"""The camera image of the scene: exact-coverage shapes, shading, blur, lighting and noise.

Anti-aliasing is exact: the alpha of a pixel is the share of its square that the polygon
covers (pixel (i, j) has its centre at (x=i, y=j) and covers [i-0.5, i+0.5] × [j-0.5, j+0.5],
the coordinates of the ground truth), computed analytically by :func:`area_coverage`, so an
edge in the image is where the truth says, not biased outward as OpenCV's ``LINE_AA`` fill
is (about 0.7 px a side).

Deterministic: the same scenario, seed and inputs give the same frames bit for bit, whatever
the wall clock did. The noise of frame n is a function of (seed, n) only: a bank of
H·W·3 + 2²⁰ Gaussian samples (σ = ``noise_std``, float32, 8 MB at 640×480) is drawn once per
seed from numpy's generator seeded with the seed, and frame n takes the contiguous run of
H·W·3 samples at an offset drawn from (seed, n). Within a frame the noise is white
(independent samples); at one pixel it is independent from frame to frame (two frames share
an offset with probability one in a million), though frame m's noise is frame n's shifted
by the difference of their offsets. Drawing 921 600 fresh samples cost 3 ms a 640×480 frame;
the bank costs 25-40 ms once, an offset nothing. The lighting drift is a function of
simulated time.

Layers that are the same as in the previous frame from the bottom up (the table, a fixed
object, the arm and palm while only the fingers move) are composited onto the background
once and reused while they stay the same; without lighting drift or blur, only the window
around the other layers is composited again, and the rest of the frame is that base plus
noise. Both give the same frame bit for bit as compositing every layer of every frame.

Shading only darkens a shape towards one corner (its value, not its hue), so every object
keeps one hue for a colour tracker.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import functools
import math

import cv2
import numpy as np

from fma_sim_camera.scenario import Color, RenderSpec

#: Extra samples in the noise bank beyond one frame: the number of distinct offsets.
_BANK_EXTRA = 1 << 20
#: Mixed into the bank's seed, so it is not the stream of other generators seeded alike.
_BANK_STREAM = 0x6E6F697365


@dataclass(frozen=True)
class Layer:
    """One filled polygon, drawn over what is below it."""

    polygon: np.ndarray  # (N, 2) pixels, x right, y down
    color: Color
    shaded: bool = True


#: A pixel window (x0, y0, width, height): pixels x0 .. x0 + width - 1, y0 .. y0 + height - 1.
Window = tuple[int, int, int, int]


def area_coverage(polygon: np.ndarray, x0: int, y0: int, width: int,
                  height: int) -> np.ndarray:
    """The share of each pixel of a window covered by ``polygon``: (height, width) float32.

    Pixel (x0 + i, y0 + j) covers [x0+i-0.5, x0+i+0.5] × [y0+j-0.5, y0+j+0.5]. Exact (to
    float64 rounding) for a simple polygon of either winding; parts of the polygon outside
    the window are allowed. See :func:`area_coverages`.
    """
    return area_coverages([polygon], [(x0, y0, width, height)])[0]


def area_coverages(polygons: Sequence[np.ndarray], windows: Sequence[Window]) -> list[np.ndarray]:
    """:func:`area_coverage` of each polygon in its window, computed together.

    Every edge is cut at the pixel grid, and each piece adds its signed height to the
    pixels right of it in its row, in part to its own pixel (the share of the pixel right
    of the piece), as font rasterisers do; a running sum along each row then gives the
    covered area of every pixel. The pieces of all polygons go through one set of numpy
    calls (their rows stacked), which is what costs here, not the arithmetic. An
    axis-aligned rectangle is a product of two 1-D overlaps.
    """
    results: list[np.ndarray | None] = [None] * len(polygons)
    shapes, boxes = [], []
    for i, (polygon, window) in enumerate(zip(polygons, windows, strict=True)):
        p = np.asarray(polygon, dtype=float)
        if len(p) == 4 and _axis_aligned(p):
            results[i] = _rectangle_coverage(p, *window)
        else:
            shapes.append((i, p))
            boxes.append(window)
    if shapes:
        for (i, _), coverage in zip(shapes, _edge_coverages([p for _, p in shapes], boxes),
                                    strict=True):
            results[i] = coverage
    return results  # type: ignore[return-value]


def _edge_coverages(polygons: list[np.ndarray], windows: list[Window]) -> list[np.ndarray]:
    lengths = np.array([len(p) for p in polygons])
    x0s, y0s, widths, heights = (np.array(column) for column in zip(*windows, strict=True))
    row_base = np.concatenate(([0], np.cumsum(heights)))
    stride = int(widths.max()) + 2
    points = np.concatenate(polygons)
    # Window coordinates: pixel (i, j) of a window is the unit square [i, i+1] × [j, j+1].
    ua = points[:, 0] - (np.repeat(x0s, lengths) - 0.5)
    va = points[:, 1] - (np.repeat(y0s, lengths) - 0.5)
    following = np.arange(1, len(points) + 1)
    ends = np.cumsum(lengths)
    following[ends - 1] = ends - lengths  # each polygon closes on its own first point
    ub, vb = ua[following], va[following]
    owner_polygon = np.repeat(np.arange(len(polygons)), lengths)
    width_of, height_of = widths[owner_polygon], heights[owner_polygon]
    # Horizontal edges add nothing; edges above or below their window neither.
    keep = (va != vb) & (np.maximum(va, vb) > 0.0) & (np.minimum(va, vb) < height_of)
    ua, va, ub, vb = ua[keep], va[keep], ub[keep], vb[keep]
    width_of, height_of = width_of[keep], height_of[keep]
    base_of = row_base[owner_polygon[keep]]
    du = ub - ua
    dv = vb - va
    # The part of each edge within 0 ≤ v ≤ height, as an interval of its parameter t.
    t_top = -va / dv
    t_bottom = (height_of - va) / dv
    t_lo = np.clip(np.minimum(t_top, t_bottom), 0.0, 1.0)
    t_hi = np.clip(np.maximum(t_top, t_bottom), 0.0, 1.0)
    # Where each clipped edge crosses the vertical grid lines u = 0..width and the
    # horizontal lines inside the window: for both at once, start + (k - first) / slope.
    start = np.concatenate((ua, va))
    slope = np.concatenate((du, dv))
    from_ = start + np.concatenate((t_lo, t_lo)) * slope
    to = start + np.concatenate((t_hi, t_hi)) * slope
    edges = ua.size
    first = np.floor(np.minimum(from_, to)) + 1.0
    first[:edges] = np.maximum(first[:edges], 0.0)
    last = np.ceil(np.maximum(from_, to)) - 1.0
    last[:edges] = np.minimum(last[:edges], width_of)
    count = np.maximum(last - first + 1.0, 0.0).astype(np.intp)
    owner = np.repeat(np.arange(2 * edges), count)
    step = np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count)
    crossing = (first[owner] + step - start[owner]) / slope[owner]
    owner %= edges
    index = np.arange(edges)
    owner = np.concatenate((index, index, owner))
    t = np.concatenate((t_lo, t_hi, crossing))
    order = np.lexsort((t, owner))
    owner, t = owner[order], t[order]
    piece = owner[1:] == owner[:-1]
    e, ta, tb = owner[:-1][piece], t[:-1][piece], t[1:][piece]
    rise = (tb - ta) * dv[e]
    middle = 0.5 * (ta + tb)
    v_mid = va[e] + middle * dv[e]
    # Pieces left of the window act at its left edge, those right of it nowhere.
    u_mid = np.minimum(np.maximum(ua[e] + middle * du[e], 0.0), width_of[e])
    row = np.minimum(np.maximum(v_mid, 0.0), height_of[e] - 1).astype(np.intp)
    col = u_mid.astype(np.intp)  # floor: u_mid ≥ 0
    fraction = u_mid - col
    cell = (base_of[e] + row) * stride + col
    acc: np.ndarray = np.bincount(np.concatenate((cell, cell + 1)),
                      weights=np.concatenate((rise * (1.0 - fraction), rise * fraction)),
                      minlength=int(row_base[-1]) * stride)
    acc = acc.astype(np.float64, copy=False).reshape(-1, stride)  # no pieces: int64 zeros
    # Running sums along the rows, as differences of rows of OpenCV's 2-D integral (much
    # faster than numpy's cumsum); the windows' rows are stacked, so one integral does.
    total = cv2.integral(acc, sdepth=cv2.CV_64F)
    coverages = []
    for base, width, height in zip(row_base[:-1], widths, heights, strict=True):
        coverage = cv2.absdiff(total[base + 1:base + height + 1, 1:width + 1],
                               total[base:base + height, 1:width + 1])
        cv2.min(coverage, 1.0, dst=coverage)
        coverages.append(coverage.astype(np.float32))
    return coverages


def _axis_aligned(p: np.ndarray) -> bool:
    """A quadrilateral whose edges alternate horizontal and vertical."""
    nxt = np.roll(p, -1, axis=0)
    horizontal = p[:, 1] == nxt[:, 1]
    vertical = p[:, 0] == nxt[:, 0]
    return bool(np.all(horizontal ^ vertical) and np.all(horizontal[:-1] != horizontal[1:]))


def _rectangle_coverage(p: np.ndarray, x0: int, y0: int, width: int,
                        height: int) -> np.ndarray:
    """:func:`area_coverage` of an axis-aligned rectangle: a product of 1-D overlaps."""
    def overlap(lo: float, hi: float, first: int, count: int) -> np.ndarray:
        centres = np.arange(first, first + count, dtype=float)
        return np.clip(np.minimum(centres + 0.5, hi) - np.maximum(centres - 0.5, lo), 0.0, 1.0)

    xs = overlap(float(p[:, 0].min()), float(p[:, 0].max()), x0, width)
    ys = overlap(float(p[:, 1].min()), float(p[:, 1].max()), y0, height)
    return np.outer(ys, xs).astype(np.float32)


@functools.lru_cache(maxsize=4)
def _noise_bank(seed: int, length: int, std: float) -> np.ndarray:
    """``length`` Gaussian samples of σ ``std``, float32, a function of the arguments only."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, _BANK_STREAM])))
    bank = rng.standard_normal(length, dtype=np.float32)
    bank *= np.float32(std)
    bank.flags.writeable = False
    return bank


def frame_noise(seed: int, frame_index: int, height: int, width: int,
                std: float) -> np.ndarray:
    """Gaussian noise of σ ``std`` for frame ``frame_index``, (H, W, 3) float32, read-only.

    A function of (seed, index) only: a run of the seed's noise bank at an offset drawn
    from (seed, index) (see the module doc).
    """
    size = height * width * 3
    bank = _noise_bank(int(seed), size + _BANK_EXTRA, float(std))
    state = np.random.SeedSequence([int(seed), int(frame_index)]).generate_state(1)
    offset = int(state[0]) % (_BANK_EXTRA + 1)
    return bank[offset:offset + size].reshape(height, width, 3)


def _layer_key(layer: Layer) -> tuple:
    polygon = np.asarray(layer.polygon, dtype=float)
    return (polygon.shape, polygon.tobytes(), tuple(float(c) for c in layer.color),
            bool(layer.shaded))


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
        # The background with the bottom layers that did not change (see the module doc).
        self._base = self._background
        self._base_keys: list[tuple] = []
        self._previous_keys: list[tuple] = []
        # Reused for every frame: a fresh 3.7 MB array costs its page faults each time.
        self._work = np.empty_like(self._background)

    def render(self, layers: Sequence[Layer], time: float, frame_index: int) -> np.ndarray:
        """An (H, W, 3) uint8 RGB image of ``layers`` (first drawn first).

        Composited in float, blurred, then noise added and rounded to 8 bits with saturation.
        """
        moving = self._moving_layers(layers)
        drift = self.spec.lighting_drift > 0.0
        if self.spec.noise_std > 0.0 and not drift and self.spec.blur_sigma <= 0.0:
            return self._render_window(moving, frame_index)
        image = self._work
        np.copyto(image, self._base)
        self._draw(image, moving)
        if drift:
            gain = 1.0 + self.spec.lighting_drift * math.sin(
                2.0 * math.pi * time / self.spec.drift_period)
            image *= np.float32(gain)
        if self.spec.blur_sigma > 0.0:
            image = cv2.GaussianBlur(image, (0, 0), self.spec.blur_sigma)
        if self.spec.noise_std > 0.0:
            return cv2.add(image, self.noise(frame_index), dtype=cv2.CV_8U)
        return cv2.add(image, 0.0, dtype=cv2.CV_8U)  # rounds, saturates

    def _render_window(self, layers: Sequence[Layer], frame_index: int) -> np.ndarray:
        """:meth:`render` without drift or blur: the layers composited in their window only.

        Outside the window that holds the moving layers the frame is the base plus noise;
        inside, the base is copied to the work buffer, the layers drawn there and the noise
        added. The same arithmetic pixel by pixel as compositing the whole frame, with one
        pass over the frame instead of three.
        """
        noise = self.noise(frame_index)
        out = np.empty((self.height, self.width, 3), dtype=np.uint8)
        windows = [w for w in (self._window(layer.polygon) for layer in layers) if w]
        if not windows:
            return cv2.add(self._base, noise, dst=out, dtype=cv2.CV_8U)
        x0 = min(w[0] for w in windows)
        y0 = min(w[1] for w in windows)
        x1 = max(w[0] + w[2] for w in windows)
        y1 = max(w[1] + w[3] for w in windows)
        bands = [(slice(0, y0), slice(None)), (slice(y1, None), slice(None)),
                 (slice(y0, y1), slice(0, x0)), (slice(y0, y1), slice(x1, None))]
        for rows, columns in bands:
            if out[rows, columns].size:
                cv2.add(self._base[rows, columns], noise[rows, columns],
                        dst=out[rows, columns], dtype=cv2.CV_8U)
        inside = (slice(y0, y1), slice(x0, x1))
        np.copyto(self._work[inside], self._base[inside])
        self._draw(self._work, layers)
        cv2.add(self._work[inside], noise[inside], dst=out[inside], dtype=cv2.CV_8U)
        return out

    def _moving_layers(self, layers: Sequence[Layer]) -> Sequence[Layer]:
        """The layers above the cached base, after updating the base (see the module doc)."""
        keys = [_layer_key(layer) for layer in layers]
        same = 0
        for key, previous in zip(keys, self._previous_keys, strict=False):
            if key != previous:
                break
            same += 1
        self._previous_keys = keys
        cached = len(self._base_keys)
        if keys[:cached] != self._base_keys or same > cached:
            # The unchanged bottom layers are not those of the base: composite them once.
            base = self._background.copy()
            self._draw(base, layers[:same])
            self._base, self._base_keys, cached = base, keys[:same], same
        return layers[cached:]

    def noise(self, frame_index: int) -> np.ndarray:
        """Gaussian sensor noise of frame ``frame_index``, (H, W, 3) float32, read-only.

        See :func:`frame_noise`.
        """
        return frame_noise(self.seed, frame_index, self.height, self.width,
                           self.spec.noise_std)

    def _window(self, polygon: np.ndarray) -> Window | None:
        """The pixels the polygon's bounding box reaches (pixel i covers [i-0.5, i+0.5])."""
        p = np.asarray(polygon, dtype=float)
        lo, hi = p.min(axis=0), p.max(axis=0)
        x0 = max(math.floor(lo[0] + 0.5), 0)
        y0 = max(math.floor(lo[1] + 0.5), 0)
        x1 = min(math.floor(hi[0] + 0.5) + 1, self.width)
        y1 = min(math.floor(hi[1] + 0.5) + 1, self.height)
        if x1 <= x0 or y1 <= y0:
            return None
        return (x0, y0, x1 - x0, y1 - y0)

    def _draw(self, image: np.ndarray, layers: Sequence[Layer]) -> None:
        """Composite ``layers`` in order onto ``image`` (float32, H×W×3), in place."""
        visible = [(layer, w) for layer in layers if (w := self._window(layer.polygon))]
        if not visible:
            return
        coverages = area_coverages([layer.polygon for layer, _ in visible],
                                   [w for _, w in visible])
        for (layer, (x0, y0, width, height)), coverage in zip(visible, coverages, strict=True):
            alpha = cv2.merge([coverage, coverage, coverage])
            color = [float(c) for c in layer.color]
            region = image[y0:y0 + height, x0:x0 + width]  # a view: OpenCV writes into it
            if layer.shaded and self.spec.shading > 0.0:
                # Light from the top left: darker towards the shape's bottom right.
                polygon = np.asarray(layer.polygon, dtype=float)
                lo, hi = polygon.min(axis=0), polygon.max(axis=0)
                span = np.maximum(hi - lo, 1.0).astype(np.float32)
                lo = lo.astype(np.float32)
                xs = (np.arange(x0, x0 + width, dtype=np.float32) - lo[0]) / span[0]
                ys = (np.arange(y0, y0 + height, dtype=np.float32) - lo[1]) / span[1]
                ramp = np.clip(0.5 * np.add.outer(ys, xs), 0.0, 1.0)
                gain = 1.0 - np.float32(self.spec.shading) * ramp
                shade = cv2.merge([gain * np.float32(c) for c in color])
                difference = cv2.subtract(shade, region)
            else:
                # OpenCV takes a scalar as a 4-tuple; its stubs only know arrays.
                difference = cv2.subtract((*color, 0.0), region)  # type: ignore[call-overload]
            # region += alpha · (shade − region)
            cv2.multiply(difference, alpha, dst=difference)
            cv2.add(region, difference, dst=region)
