"""The realistic look: textured, lit and shadowed parts seen through a real sensor.

Per frame, back to front (see the package's modules for each step's model):

1. the **base**: the textured backdrop and table, lit by the key light's fall-off, with the
   static distractors, made once; the lens (defocus, vignetting) applied to a copy of it once;
2. in the window round the moving parts only: the base again, the objects' **shadows**, the
   objects, the gripper's shadows (on the table, the backdrop and the objects), the gripper;
   each part **shaded** from its normals and material, under a key light that drifts, and
   **smeared** by its motion during the exposure; then the lens, as for the base;
3. the whole frame: the **exposure** (light drift, mains flicker, auto-exposure gain), **shot
   and read noise**, rounding to 8 bits; optionally JPEG.

The coverage of each part is the exact area coverage of
:func:`fma_sim_camera.render.area_coverages`, and nothing after it moves an outline: shading,
highlights and shadows change colours only, the lens blurs both sides of an edge alike, and
the motion smear is centred on the part's position at the frame's time (the middle of the
exposure). So the ground truth stays exact.

Deterministic: textures and distractors come from the seed, the noise of frame n from
(seed, n) as in the flat look, the light's drift from simulated time, and the auto-exposure
from the frames before: the same inputs give the same frames.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import math

import cv2
import numpy as np

from fma_sim_camera.realistic import sensor
from fma_sim_camera.realistic.materials import BACKDROP, POSTER, Material
from fma_sim_camera.realistic.shading import (
    SurfaceMaps,
    TextureGains,
    flat_surface,
    reflected,
    round_surface,
    sample_texture,
    texture_gains,
)
from fma_sim_camera.realistic.shadows import shadow_light, shadow_offset
from fma_sim_camera.realistic.textures import texture
from fma_sim_camera.render import area_coverages, frame_noise
from fma_sim_camera.scenario import RealisticSpec

Window = tuple[int, int, int, int]
#: Streams of the seed: one per texture, by part name, so adding a part changes no other.
_BACKDROP_STREAM, _POSTER_STREAM = 101, 102


@dataclass(frozen=True)
class Part:
    """One thing the camera sees, with what it is made of and how it is shaped in depth."""

    name: str
    polygon: np.ndarray  # (N, 2) pixels: the exact outline (the ground truth)
    material: Material
    gripper: bool = False  # casts its shadow after the objects are drawn (onto them)
    axis: np.ndarray | None = None  # round parts: the centre line, pixels
    radius: float = 0.0  # round parts: the tube's radius; flat parts: the bevel, px
    anchor: tuple[float, float] = (0.0, 0.0)  # flat parts: where the texture is pinned
    texture_size: tuple[int, int] = (0, 0)  # (rows, columns) of its texture; 0: from window
    casts_shadow: bool = True


#: A part closer than this (px, every point of its outline and axis) to where its surface
#: was made keeps that surface: its shading differs by a fraction of a level.
_SURFACE_STEP_PX = 0.02


@dataclass(frozen=True)
class _Shape:
    """Where a part was when its surface was made."""

    box: Window
    polygon: np.ndarray
    axis: np.ndarray | None
    radius: float

    @staticmethod
    def of(part: Part, box: Window) -> _Shape:
        return _Shape(box, np.array(part.polygon, dtype=float),
                      None if part.axis is None else np.array(part.axis, dtype=float),
                      part.radius)

    def near(self, part: Part, box: Window) -> bool:
        """Is ``part`` in ``box`` within :data:`_SURFACE_STEP_PX` of this shape?"""
        if box != self.box or part.radius != self.radius or (part.axis is None) != (
                self.axis is None):
            return False
        pairs = [(np.asarray(part.polygon, dtype=float), self.polygon)]
        if part.axis is not None and self.axis is not None:
            pairs.append((np.asarray(part.axis, dtype=float), self.axis))
        return all(a.shape == b.shape and float(np.max(np.abs(a - b))) <= _SURFACE_STEP_PX
                   for a, b in pairs)


@dataclass
class _Geometry:
    """What a part needs to be drawn in its box, while it stays put (see _geometries)."""

    coverage: np.ndarray
    surface: SurfaceMaps
    gains: TextureGains
    made_from: _Shape  # where the part was when its surface was made
    light_key: tuple | None = None  # the light the colour below was shaded under
    colour: np.ndarray | None = None
    _coverage3: np.ndarray | None = field(default=None, repr=False)

    @property
    def coverage3(self) -> np.ndarray:
        """The coverage in three channels, as OpenCV's products with a colour take it."""
        if self._coverage3 is None:
            self._coverage3 = cv2.merge([self.coverage] * 3)
        return self._coverage3


#: The light moves less than this (px) or changes by less than this share: shading kept.
_LIGHT_STEP_PX = 1.0
_INTENSITY_STEP = 1e-3


@dataclass
class _PartMemory:
    """What the renderer keeps of a part between frames."""

    centroid: np.ndarray  # where it was in the last frame (its motion smears the next)
    texture: np.ndarray | None = field(default=None, repr=False)


def _outside(old: tuple[slice, slice], new: tuple[slice, slice] | None
             ) -> list[tuple[slice, slice]]:
    """The rectangle ``old`` (rows, columns) less ``new``, as at most four rectangles."""
    if new is None:
        return [old]
    top, bottom = max(old[0].start, new[0].start), min(old[0].stop, new[0].stop)
    left, right = max(old[1].start, new[1].start), min(old[1].stop, new[1].stop)
    if top >= bottom or left >= right:  # apart
        return [old]
    pieces = [(slice(old[0].start, top), old[1]), (slice(bottom, old[0].stop), old[1]),
              (slice(top, bottom), slice(old[1].start, left)),
              (slice(top, bottom), slice(right, old[1].stop))]
    return [(r, c) for r, c in pieces if r.stop > r.start and c.stop > c.start]


def _stream(name: str) -> int:
    return int.from_bytes(name.encode()[:12].ljust(12, b'\0'), 'little') % (1 << 62)


class RealisticRenderer:
    """Frames of the realistic look: ``render(parts, time, index)`` → (H, W, 3) uint8 RGB."""

    def __init__(self, spec: RealisticSpec, width: int, height: int, pixels_per_metre: float,
                 seed: int, static_parts: Sequence[Part]) -> None:
        self.spec = spec
        self.width, self.height = width, height
        self.seed = int(seed)
        self.pixels_per_metre = pixels_per_metre
        light = spec.light
        self._light_home = np.array([0.5 * width + light.position[0] * pixels_per_metre,
                                     0.5 * height - light.position[1] * pixels_per_metre,
                                     light.position[2] * pixels_per_metre])
        # The key light's fall-off at the image centre: brightness 1 there.
        self._falloff_centre = self._falloff(0.5 * width, 0.5 * height)
        self._memory: dict[str, _PartMemory] = {}
        self._geometry_cache: dict[str, tuple[tuple, _Geometry]] = {}
        self._previous_time: float | None = None
        self._exposure = sensor.AutoExposure(spec.sensor.auto_exposure)
        self._vignette = sensor.vignette(width, height, spec.sensor.vignetting)
        self.static_parts = tuple(static_parts)  # table, distractors: in the base
        self._base_scene = self._make_base(static_parts)
        lens = sensor.defocus(self._base_scene, spec.sensor.defocus_sigma)
        self._base_image = np.ascontiguousarray(lens * self._vignette, dtype=np.float32)
        # The frame before the sensor and its noise's σ: only the window of the last frame
        # differs from the base's.
        self._work = self._base_image.copy()
        self._sigma_base = sensor.noise_sigma(self._base_image, spec.sensor.read_noise,
                                              spec.sensor.shot_noise)
        self._sigma = self._sigma_base.copy()
        self._dirty: tuple[slice, slice] | None = None
        # Pixels of margin round the window for blur kernels to see what is beside it.
        self._margin = math.ceil(3.0 * spec.sensor.defocus_sigma) + 2

    # ---------------------------------------------------------------- the base
    def _make_base(self, static_parts: Sequence[Part]) -> np.ndarray:
        h, w = self.height, self.width
        light = self._light_home
        xs = np.arange(w, dtype=np.float32)[None, :]
        ys = np.arange(h, dtype=np.float32)[:, None]
        distance = np.sqrt((xs - light[0]) ** 2 + (ys - light[1]) ** 2 + light[2] ** 2)
        falloff = (light[2] / distance) ** 3  # n·L / r², normalised: 1 below the light
        falloff /= np.float32(self._falloff_centre)
        irradiance = self.spec.light.ambient + self.spec.light.intensity * falloff
        wall = texture('speckle', (h, w), self.seed, _BACKDROP_STREAM)
        base = (np.float32(1.0) + np.float32(BACKDROP.texture_strength) * wall)[..., None] * (
            np.asarray(BACKDROP.albedo, dtype=np.float32))
        # A printed poster on the wall, in a top corner away from the gripper.
        pw, ph = int(0.22 * w), int(0.2 * h)
        rng = np.random.default_rng([self.seed, _POSTER_STREAM])
        px = int(rng.uniform(0.02, 0.06) * w) if rng.random() < 0.5 else int(
            w - pw - rng.uniform(0.02, 0.06) * w)
        py = int(rng.uniform(0.03, 0.08) * h)
        ink = texture('printed', (ph, pw), self.seed, _POSTER_STREAM)
        base[py:py + ph, px:px + pw] = (np.float32(1.0) + np.float32(POSTER.texture_strength)
                                        * ink)[..., None] * np.asarray(POSTER.albedo,
                                                                       dtype=np.float32)
        base *= irradiance[..., None]
        base = np.ascontiguousarray(base, dtype=np.float32)
        self._draw_group(base, static_parts, (0, 0, w, h), self._light_home, None)
        return base

    def _falloff(self, x: float, y: float, light: np.ndarray | None = None) -> float:
        light = self._light_home if light is None else light
        distance = math.sqrt((x - light[0]) ** 2 + (y - light[1]) ** 2 + light[2] ** 2)
        return float((light[2] / distance) ** 3)

    # ---------------------------------------------------------------- a frame
    def light_position(self, time: float) -> np.ndarray:
        """Where the key light is at ``time`` (pixels; z towards the camera): it wanders."""
        wander = self.spec.light.wander * self.pixels_per_metre
        phase = 2.0 * math.pi * time / self.spec.light.drift_period
        return self._light_home + np.array([wander * math.sin(phase),
                                            0.5 * wander * math.sin(1.7 * phase + 1.0), 0.0])

    def exposure_gain(self, time: float) -> float:
        """Light drift × mains flicker × the auto-exposure's gain, for the frame at ``time``."""
        light = self.spec.light
        drift = 1.0 + light.drift * math.sin(2.0 * math.pi * time / light.drift_period + 0.5)
        flicker = 1.0 + light.flicker * math.sin(2.0 * math.pi * 2.0 * light.mains_hz * time)
        return drift * flicker * self._exposure.gain

    def render(self, parts: Sequence[Part], time: float, frame_index: int) -> np.ndarray:
        dt = None if self._previous_time is None else time - self._previous_time
        self._previous_time = time
        light_position = self.light_position(time)
        image = self._work
        window = self._window(parts, light_position)
        changed = self._inner(window) if window is not None else None
        if self._dirty is not None:  # back to the base where the last frame drew and this
            for rows, columns in _outside(self._dirty, changed):  # one will not draw again
                np.copyto(image[rows, columns], self._base_image[rows, columns])
                np.copyto(self._sigma[rows, columns], self._sigma_base[rows, columns])
        self._dirty = changed
        if window is not None and changed is not None:  # (either both or neither)
            self._render_window(image, parts, window, light_position, dt)
            sensor.noise_sigma(image[changed], self.spec.sensor.read_noise,
                               self.spec.sensor.shot_noise, out=self._sigma[changed])
        noise = frame_noise(self.seed, frame_index, self.height, self.width, 1.0)
        out = np.empty((self.height, self.width, 3), dtype=np.uint8)
        sensor.sensor_output(image, self.exposure_gain(time), noise, self._sigma, out)
        self._exposure.update(float(np.mean(cv2.mean(out)[:3])), time)
        if self.spec.sensor.jpeg_quality > 0:
            out = sensor.jpeg_roundtrip(out, self.spec.sensor.jpeg_quality)
        return out

    def _render_window(self, image: np.ndarray, parts: Sequence[Part], window: Window,
                       light_position: np.ndarray, dt: float | None) -> None:
        """Draw the moving parts into ``image`` within ``window``: all of its pixels in
        :meth:`_inner` (``window`` without the margin its blur needs, but at the image's
        edges)."""
        x0, y0, w, h = window
        region = self._base_scene[y0:y0 + h, x0:x0 + w].copy()
        objects = [p for p in parts if not p.gripper]
        gripper = [p for p in parts if p.gripper]
        key = light_position - np.array([x0 + 0.5 * w, y0 + 0.5 * h, 0.0])
        key /= np.linalg.norm(key)
        offset = shadow_offset(key, self.spec.shadow_depth * self.pixels_per_metre)
        softness = self.spec.shadow_softness * self.pixels_per_metre
        strength = self.spec.shadow_strength
        for group in (objects, gripper):
            casters = [p.polygon for p in group if p.casts_shadow]
            if casters:
                light, reach = shadow_light(casters, offset, softness, window, strength)
                if light.size:  # region[reach] is a view: OpenCV writes into it
                    cv2.multiply(region[reach], light, dst=region[reach])
            self._draw_group(region, group, window, light_position, dt)
        lens = sensor.defocus(region, self.spec.sensor.defocus_sigma)
        ys, xs = self._inner(window)
        inner = (slice(ys.start - y0, ys.stop - y0), slice(xs.start - x0, xs.stop - x0))
        cv2.multiply(lens[inner], self._vignette[ys, xs], dst=image[ys, xs])

    def _inner(self, window: Window) -> tuple[slice, slice]:
        """The rows and columns of the image that rendering ``window`` sets."""
        x0, y0, w, h = window
        m = self._margin
        return (slice(y0 + m if y0 > 0 else 0, y0 + h - m if y0 + h < self.height else y0 + h),
                slice(x0 + m if x0 > 0 else 0, x0 + w - m if x0 + w < self.width else x0 + w))

    def _window(self, parts: Sequence[Part], light_position: np.ndarray) -> Window | None:
        """The pixels the moving parts, their shadows, smear and blur can reach."""
        if not parts:
            return None
        points = np.concatenate([np.asarray(p.polygon, dtype=float) for p in parts])
        lo, hi = points.min(axis=0), points.max(axis=0)
        key = light_position - np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.0])
        offset = shadow_offset(key / np.linalg.norm(key),
                               self.spec.shadow_depth * self.pixels_per_metre)
        reach = (3.0 * self.spec.shadow_softness * self.pixels_per_metre + self._margin + 8.0)
        lo = np.minimum(lo, lo + offset) - reach
        hi = np.maximum(hi, hi + offset) + reach
        x0, y0 = max(math.floor(lo[0]), 0), max(math.floor(lo[1]), 0)
        x1 = min(math.ceil(hi[0]) + 1, self.width)
        y1 = min(math.ceil(hi[1]) + 1, self.height)
        if x1 <= x0 or y1 <= y0:
            return None
        return (x0, y0, x1 - x0, y1 - y0)

    # ---------------------------------------------------------------- the parts
    def _draw_group(self, region: np.ndarray, parts: Sequence[Part], window: Window,
                    light_position: np.ndarray, dt: float | None) -> None:
        """Composite ``parts`` in order onto ``region`` (the image's ``window``), in place.

        The coverage of every part that moved is computed in one batch (numpy's cost per
        call, not the arithmetic, is what a coverage costs at these sizes).
        """
        drawn = []
        for part in parts:
            centroid = np.asarray(part.polygon, dtype=float).mean(axis=0)
            intensity = self._falloff(centroid[0], centroid[1], light_position) / \
                self._falloff_centre
            memory = self._memory.get(part.name)
            kernel = None
            if memory is not None and dt is not None and dt > 0.0:
                smear = (centroid - memory.centroid) * (self.spec.sensor.exposure / dt)
                kernel = sensor.motion_kernel(smear)
            pad = (kernel.shape[0] // 2 + 1) if kernel is not None else 1
            box = self._part_box(part.polygon, window, pad)
            self._remember(part)
            self._memory[part.name].centroid = centroid
            if box is not None:
                drawn.append((part, box, kernel, intensity, centroid))
        geometries = self._geometries([(part, box) for part, box, *_ in drawn])
        for (part, box, kernel, intensity, centroid), geometry in zip(drawn, geometries,
                                                                      strict=True):
            self._draw(region, part, window, box, geometry, kernel, intensity, centroid,
                       light_position)

    def _draw(self, region: np.ndarray, part: Part, window: Window, box: Window,
              geometry: _Geometry, kernel: np.ndarray | None, intensity: float,
              centroid: np.ndarray, light_position: np.ndarray) -> None:
        """Composite one part, shaded and smeared, onto ``region``, in place."""
        coverage = geometry.coverage
        light_key = (tuple(np.round(light_position / _LIGHT_STEP_PX).astype(int)),
                     round(intensity / _INTENSITY_STEP))
        if geometry.colour is None or geometry.light_key != light_key:
            key = light_position - np.array([centroid[0], centroid[1], 0.0])
            key = (key / np.linalg.norm(key)).astype(np.float32)
            geometry.colour = reflected(part.material, geometry.surface, geometry.gains, key,
                                        intensity * self.spec.light.intensity,
                                        self.spec.light.ambient)
            geometry.light_key = light_key
        colour = geometry.colour
        alpha = geometry.coverage3
        if kernel is not None:
            colour = cv2.filter2D(cv2.multiply(colour, alpha), -1, kernel,
                                  borderType=cv2.BORDER_CONSTANT)
            alpha = cv2.merge([cv2.filter2D(coverage, -1, kernel,
                                            borderType=cv2.BORDER_CONSTANT)] * 3)
            # Back from premultiplied: the smeared colour where the smeared part is. (Three
            # channels on both sides: numpy's broadcasting over the last axis is slow.)
            np.divide(colour, np.maximum(alpha, np.float32(1e-6)), out=colour)
        bx, by, bw, bh = box
        wx, wy = bx - window[0], by - window[1]
        target = region[wy:wy + bh, wx:wx + bw]  # a view: OpenCV writes into it
        # target += α · (colour − target)
        difference = cv2.subtract(colour, target)
        cv2.multiply(difference, alpha, dst=difference)
        cv2.add(target, difference, dst=target)

    def _geometries(self, items: Sequence[tuple[Part, Window]]) -> list[_Geometry]:
        """Coverage, surface and texture of each part in its box, and its shading under a
        light: reused while it stays put (and the shading while the light does).

        A part that moved by less than :data:`_SURFACE_STEP_PX` from where its surface was
        made (a finger squeezing an object creeps by a thousandth of a pixel a frame)
        keeps its surface, texture and shading; its coverage, the truth, is new.
        """
        keys, found, missing, nearby = [], [], [], []
        for index, (part, box) in enumerate(items):
            axis = part.axis.tobytes() if part.axis is not None else b''
            key = (box, np.asarray(part.polygon, dtype=float).tobytes(), axis, part.radius)
            cached = self._geometry_cache.get(part.name)
            keys.append(key)
            found.append(cached[1] if cached is not None and cached[0] == key else None)
            if found[-1] is None:
                missing.append(index)
                nearby.append(cached is not None and cached[1].made_from.near(part, box))
        coverages = area_coverages([items[i][0].polygon for i in missing],
                                   [items[i][1] for i in missing]) if missing else []
        for index, coverage, near in zip(missing, coverages, nearby, strict=True):
            part, box = items[index]
            if near:
                old = self._geometry_cache[part.name][1]
                geometry = _Geometry(coverage, old.surface, old.gains, old.made_from,
                                     old.light_key, old.colour)
            else:
                material = part.material
                if part.axis is not None:
                    surface = round_surface(part.axis, part.radius, box, material.threads,
                                            material.thread_pitch_px)
                else:
                    surface = flat_surface(coverage, part.radius, part.anchor, box)
                grain = sample_texture(self._texture(part, surface), surface)
                geometry = _Geometry(coverage, surface, texture_gains(material, grain),
                                     _Shape.of(part, box))
            self._geometry_cache[part.name] = (keys[index], geometry)
            found[index] = geometry
        return [g for g in found if g is not None]

    def _part_box(self, polygon: np.ndarray, window: Window, pad: int) -> Window | None:
        p = np.asarray(polygon, dtype=float)
        lo, hi = p.min(axis=0), p.max(axis=0)
        x0w, y0w, ww, hw = window
        x0 = max(math.floor(lo[0] + 0.5) - pad, x0w)
        y0 = max(math.floor(lo[1] + 0.5) - pad, y0w)
        x1 = min(math.floor(hi[0] + 0.5) + 1 + pad, x0w + ww)
        y1 = min(math.floor(hi[1] + 0.5) + 1 + pad, y0w + hw)
        if x1 <= x0 or y1 <= y0:
            return None
        return (x0, y0, x1 - x0, y1 - y0)

    def _texture(self, part: Part, surface: SurfaceMaps) -> np.ndarray:
        """The part's texture, made on its first draw (sized to its surface, or as asked)."""
        self._remember(part)
        memory = self._memory[part.name]
        if memory.texture is None:
            rows, columns = part.texture_size
            if rows <= 0 or columns <= 0:
                rows = math.ceil(float(np.max(surface.texture_v))) + 4
                columns = math.ceil(float(np.max(surface.texture_u))) + 4
            memory.texture = texture(part.material.texture, (rows, columns), self.seed,
                                     _stream(part.name))
        return memory.texture

    def _remember(self, part: Part) -> None:
        if part.name not in self._memory:
            self._memory[part.name] = _PartMemory(
                np.asarray(part.polygon, dtype=float).mean(axis=0))
