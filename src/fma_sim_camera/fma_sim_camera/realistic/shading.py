"""Surface normals of the parts and the light they reflect, pixel by pixel in a window.

The camera looks along −z at a scene that is flat in depth, so each part's relief is
modelled from its outline and, for round parts, its axis:

- a **round part** (a finger, a bolt, the arm) is a tube of radius r around its axis
  polyline. A pixel at image offset d from the nearest point of the axis has the normal
  n = (d_x / r, d_y / r, √(1 − |d|² / r²)): shading runs across the tube, and a shiny tube
  carries its highlight as a streak along the axis. Beyond the ends of the axis the nearest
  point is an end, which gives a finger its round tip.
- a **flat part** (a block, the palm) faces the camera, n = (0, 0, 1), with a bevel of width
  b round its outline that tilts the normal outwards by up to 45°, from the distance to
  the outline (OpenCV's distance transform).

Threads tilt a round part's normal along its axis, n += t · h · sin(2π (s + c/4) / p), for
arc length s along the axis, signed offset c across it, pitch p and depth h. Nothing here
changes which pixels a part covers: that is the exact coverage of :mod:`fma_sim_camera.render`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from fma_sim_camera.realistic.materials import Material


@dataclass(frozen=True)
class SurfaceMaps:
    """Per pixel of a window: the unit normal, and texture coordinates."""

    normal: np.ndarray  # (3, h, w) float32: x right, y down, z towards the camera
    texture_u: np.ndarray  # (h, w) float32: texture column (along the axis, or image x)
    texture_v: np.ndarray  # (h, w) float32: texture row (across the axis, or image y)


def round_surface(axis: np.ndarray, radius: float, window: tuple[int, int, int, int],
                  threads: float = 0.0, pitch: float = 4.0) -> SurfaceMaps:
    """Normals of a tube of ``radius`` px round the polyline ``axis`` (pixels), in ``window``.

    Texture coordinates: u the arc length along the axis, v the signed offset across it
    plus ``radius`` (so 0 .. 2r over the tube). Each pixel takes the sample of the axis
    (1 px apart) nearest to it, by OpenCV's distance transform, and its offset from that
    sample's tangent line. A finger's box is 10–15 k pixels, where numpy's cost per call,
    not the arithmetic, is what counts: every per-pixel quantity is one or two calls.
    """
    x0, y0, width, height = window
    samples, arc, tangents = _dense_axis(np.asarray(axis, dtype=np.float64), 1.0)
    cells = np.round(samples - (x0, y0)).astype(np.intp)
    inside = ((cells[:, 0] >= 0) & (cells[:, 0] < width) & (cells[:, 1] >= 0)
              & (cells[:, 1] < height))
    if not inside.any():  # the axis is outside the window: nearest of all samples
        inside = np.zeros(len(samples), dtype=bool)
        centre = np.array([x0 + 0.5 * width, y0 + 0.5 * height])
        inside[int(np.argmin(np.linalg.norm(samples - centre, axis=1)))] = True
        cells[inside] = np.clip(cells[inside], 0, (width - 1, height - 1))
    flat = cells[inside, 1] * width + cells[inside, 0]
    flat, first = np.unique(flat, return_index=True)  # sorted: raster order
    chosen = np.flatnonzero(inside)[first]
    seeds = np.full(height * width, 255, dtype=np.uint8)
    seeds[flat] = 0
    # DIST_LABEL_PIXEL numbers the seed pixels 1, 2, ... in raster order, i.e. in the order
    # of ``flat``: label k is sample chosen[k - 1]. So what each pixel needs of its sample
    # comes from tables by label, one lookup each.
    _, labels = cv2.distanceTransformWithLabels(seeds.reshape(height, width), cv2.DIST_L2, 5,
                                                labelType=cv2.DIST_LABEL_PIXEL)
    labels = labels.astype(np.intp)  # once, not in each lookup
    seed_labels = labels.reshape(-1)[flat]
    if not np.array_equal(seed_labels, np.arange(1, len(flat) + 1)):  # (another OpenCV)
        renumber = np.zeros(int(labels.max()) + 1, dtype=np.intp)
        renumber[seed_labels] = np.arange(1, len(flat) + 1)
        labels = renumber[labels]
    last = len(samples) - 1
    tables = np.zeros((6, len(chosen) + 1), dtype=np.float32)
    tables[0, 1:] = samples[chosen, 0] - x0
    tables[1, 1:] = samples[chosen, 1] - y0
    tables[2, 1:] = arc[chosen]
    tables[3, 1:] = tangents[chosen, 0]
    tables[4, 1:] = tangents[chosen, 1]
    # The axis' ends: −1 at the first sample, +1 at the last (past them along · end > 0).
    tables[5, 1:] = (chosen == last).astype(np.float32) - (chosen == 0)
    sx, sy, sarc, stx, sty, end = (np.take(t, labels) for t in tables)
    dx = np.arange(width, dtype=np.float32)[None, :] - sx
    dy = np.arange(height, dtype=np.float32)[:, None] - sy
    # The offset along the axis makes the texture coordinate continuous between samples;
    # inside the axis' length only the offset across it tilts the normal, past its ends
    # (a finger's round tip) all of it does.
    along = dx * stx + dy * sty
    past_end = (along != 0) if last == 0 else (along * end > 0)
    along[past_end] = 0.0
    dx -= along * stx
    dy -= along * sty
    u = sarc + along
    across = stx * dy - sty * dx  # signed: left of the axis positive
    # (Not cv2.magnitude: its result depends on the arrays' alignment in memory, by a unit
    # in the last place, which would make frames depend on the allocator.)
    distance = cv2.sqrt(dx * dx + dy * dy)
    radius32 = float(np.float32(max(radius, 1e-6)))
    # n = (d / r, √(1 − |d|²/r²)); past the tube (pixels the outline grazes) in the image plane
    scale = np.float32(1.0) / cv2.max(distance, radius32)
    reach = cv2.min(distance * np.float32(1.0 / max(radius, 1e-6)), 1.0)
    if threads > 0.0:
        nx, ny = dx * scale, dy * scale
        nz = cv2.sqrt(np.float32(1.0) - reach * reach)
        tilt = np.float32(threads) * np.sin(
            np.float32(2.0 * np.pi / pitch) * (u + np.float32(0.25) * across))
        normal = _normalised(nx + tilt * stx, ny + tilt * sty, nz)
    else:
        normal = np.empty((3, height, width), dtype=np.float32)
        np.multiply(dx, scale, out=normal[0])
        np.multiply(dy, scale, out=normal[1])
        np.multiply(reach, reach, out=normal[2])
        np.subtract(np.float32(1.0), normal[2], out=normal[2])
        cv2.sqrt(normal[2], dst=normal[2])
    return SurfaceMaps(normal, u, across + np.float32(radius))


def flat_surface(coverage: np.ndarray, bevel: float,
                 origin: tuple[float, float], window: tuple[int, int, int, int]) -> SurfaceMaps:
    """Normals of a flat part facing the camera, bevelled ``bevel`` px round its outline.

    ``coverage`` is the part's exact coverage of ``window``; texture coordinates are image
    x and y relative to ``origin`` (where the part's texture is pinned: it moves with it).
    """
    x0, y0, width, height = window
    inside = np.where(coverage > 0.5, 255, 0).astype(np.uint8)
    distance = cv2.distanceTransform(np.pad(inside, 1), cv2.DIST_L2, 3)[1:-1, 1:-1]
    gx = cv2.Sobel(distance, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(distance, cv2.CV_32F, 0, 1, ksize=3)
    length = np.sqrt(gx * gx + gy * gy) + np.float32(1e-6)
    tilt = np.clip(np.float32(1.0) - distance / np.float32(max(bevel, 1e-6)), 0.0, 1.0)
    nx, ny = -gx / length * tilt, -gy / length * tilt
    normal = _normalised(nx, ny, np.ones_like(nx))
    xs = np.arange(x0, x0 + width, dtype=np.float32) - np.float32(origin[0])
    ys = np.arange(y0, y0 + height, dtype=np.float32) - np.float32(origin[1])
    return SurfaceMaps(normal, np.broadcast_to(xs[None, :], (height, width)),
                       np.broadcast_to(ys[:, None], (height, width)))


@dataclass(frozen=True)
class TextureGains:
    """A part's texture in a window as the gains the lighting takes, computed once."""

    albedo: np.ndarray  # (h, w) float32: 1 + strength · texture
    highlight: np.ndarray  # (h, w) float32: 1 + strength / 2 · texture (a rough spot shines less)


def texture_gains(material: Material, grain: np.ndarray) -> TextureGains:
    """The gains of ``grain`` (the texture sampled in a window) for ``material``."""
    return TextureGains(
        cv2.addWeighted(grain, material.texture_strength, grain, 0.0, 1.0),
        cv2.addWeighted(grain, 0.5 * material.texture_strength, grain, 0.0, 1.0))


def reflected(material: Material, surface: SurfaceMaps, gains: TextureGains,
              light: np.ndarray, intensity: float, ambient: float) -> np.ndarray:
    """The colour each pixel of the window reflects: (h, w, 3) float32, 0..255 scale.

    ``light`` is the unit vector towards the key light (x right, y down, z to the camera).
    The module's equation per pixel, as two maps (the albedo's gain and the highlight's)
    mixed into each channel c: colour_c = albedo_c · gain + tint_c · highlight, the second
    product fused with the sum (what OpenCV's transform does, to the last bit; from two
    channels it takes a slow generic path, 0.13 ms a finger against 0.03 for these calls).
    """
    n = surface.normal
    n_dot_l = light[0] * n[0] + light[1] * n[1] + light[2] * n[2]
    wrap = float(material.wrap)
    # (ambient + environment + diffuse · intensity · max(0, (n·L + w) / (1 + w))) · texture
    scale = material.diffuse * intensity / (1.0 + wrap)
    gain = cv2.max(n_dot_l + np.float32(wrap), 0.0)
    gain = cv2.addWeighted(gain, scale, gain, 0.0, ambient + material.environment)
    cv2.multiply(gain, gains.albedo, dst=gain)
    half = light + np.array([0.0, 0.0, 1.0])
    half = (half / np.linalg.norm(half)).astype(np.float32)
    n_dot_h = cv2.max(half[0] * n[0] + half[1] * n[1] + half[2] * n[2], 0.0)
    highlight = cv2.pow(n_dot_h, material.shininess)
    cv2.multiply(highlight, gains.highlight, dst=highlight, scale=material.specular * intensity)
    albedo = np.asarray(material.albedo, dtype=np.float32)
    tint = albedo / np.float32(max(float(albedo.max()), 1.0)) if material.metallic else (
        np.ones(3, dtype=np.float32))  # a metal's highlight in its colour
    return cv2.merge([cv2.scaleAdd(highlight, float(t), gain * a)
                      for a, t in zip(albedo, tint, strict=True)])


def sample_texture(texture: np.ndarray, surface: SurfaceMaps) -> np.ndarray:
    """The texture at each pixel's texture coordinates (bilinear, mirrored past its edge)."""
    return cv2.remap(texture, np.ascontiguousarray(surface.texture_u, dtype=np.float32),
                     np.ascontiguousarray(surface.texture_v, dtype=np.float32),
                     cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


def _dense_axis(axis: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points every ``step`` px along a polyline, their arc length and unit tangent."""
    if len(axis) == 1:
        return axis, np.zeros(1), np.array([[0.0, 1.0]])
    segments = np.diff(axis, axis=0)
    lengths = np.hypot(segments[:, 0], segments[:, 1])
    cumulative = np.concatenate(([0.0], np.cumsum(lengths)))
    total = float(cumulative[-1])
    # np.linspace(0, total, count), to the last bit, without its overhead
    count = max(int(total / step) + 1, 2)
    arc = np.arange(count, dtype=np.float64)
    arc *= total / (count - 1)
    arc[-1] = total
    points = np.empty((count, 2))
    points[:, 0] = np.interp(arc, cumulative, axis[:, 0])
    points[:, 1] = np.interp(arc, cumulative, axis[:, 1])
    # arc starts at 0 = cumulative[0]: the first segment is never before 0
    which = np.minimum(np.searchsorted(cumulative, arc, side='right') - 1, len(segments) - 1)
    tangents = segments[which] / np.maximum(lengths[which], 1e-12)[:, None]
    return points, arc, tangents


def _normalised(nx: np.ndarray, ny: np.ndarray, nz: np.ndarray) -> np.ndarray:
    norm = np.sqrt(nx * nx + ny * ny + nz * nz) + np.float32(1e-12)
    return np.stack((nx / norm, ny / norm, nz / norm)).astype(np.float32)
