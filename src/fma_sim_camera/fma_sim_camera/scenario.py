"""Scenario files: what the simulated world contains, validated, and its randomised variants.

A scenario is a YAML file (see ``scenarios/*.yaml`` and the package README for every key).
Lengths are metres in the world plane (X right, Y up, origin at the image centre), angles
degrees, masses kg, colours ``[r, g, b]`` 0..255. :func:`load_scenario` reads one by name
(installed in ``share/fma_sim_camera/scenarios``) or by path and raises
:class:`ScenarioError` with one message naming the key that is wrong.

Every finger and object is uniformly coloured with its own saturated hue, and the palm, arm,
table and background are neutral: the tracker segments each object by colour, so its
configuration can be derived from :attr:`Scenario.colors`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import colorsys
import contextlib
from dataclasses import dataclass, field, replace
import math
from pathlib import Path
import re
from typing import Any

import numpy as np
import yaml

from fma_sim_camera.kinematics import FingerGeometry, StrainModel
from fma_sim_camera.realistic.materials import MATERIALS
from grasp_common.chambers import CHAMBER_SUFFIXES, FINGER_NAMES

OBJECT_KINDS = ('fixed', 'free')
#: How the camera draws the world: flat colours (the paper's idealised scene) or realistic.
LOOKS = ('flat', 'realistic')
#: Shapes of an object in depth, for the realistic look's shading.
OBJECT_SHAPES = ('box', 'cylinder')
GRAVITY = 9.81

#: Hues of tracked parts must be this far apart (degrees), and this saturated and bright.
MIN_HUE_SEPARATION_DEG = 30.0
MIN_SATURATION = 0.5
MIN_VALUE = 0.35
#: Neutral parts (background, table, palm, arm) must be at most this saturated.
MAX_NEUTRAL_SATURATION = 0.25
#: The silhouette model needs the centre line to run down the image: θ ≤ 90°.
MAX_BENDING_ANGLE = 0.5 * math.pi + 1e-9

_OBJECT_NAME = re.compile(r'^[a-z][a-z0-9_]*$')

Color = tuple[int, int, int]


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the file and the key."""


@dataclass(frozen=True)
class CameraSpec:
    width: int
    height: int
    pixels_per_metre: float
    distance: float


@dataclass(frozen=True)
class RenderSpec:
    background_top: Color
    background_bottom: Color
    noise_std: float
    blur_sigma: float
    shading: float
    lighting_drift: float
    drift_period: float


@dataclass(frozen=True)
class LightSpec:
    position: tuple[float, float, float]  # m: X, Y as the world's, Z towards the camera
    intensity: float
    ambient: float
    drift: float  # relative amplitude of the slow change of brightness
    drift_period: float  # s
    wander: float  # m: how far the light's position drifts (the highlights move)
    flicker: float  # relative amplitude of mains flicker (twice the mains frequency)
    mains_hz: float


@dataclass(frozen=True)
class SensorSpec:
    read_noise: float  # output units (0..255): σ of the noise that does not grow with signal
    shot_noise: float  # σ² per unit of signal: Poisson noise
    vignetting: float  # darkening in the corners, 0..1
    defocus_sigma: float  # px
    exposure: float  # s: motion blur is the motion during this time
    auto_exposure: float  # relative amplitude of the auto-exposure's drift
    jpeg_quality: int  # 0: off; else the frame goes through JPEG at this quality


@dataclass(frozen=True)
class RealisticSpec:
    light: LightSpec
    sensor: SensorSpec
    shadow_strength: float  # 0..1: light taken away in full shadow
    shadow_softness: float  # m: σ of the soft shadow edge
    shadow_depth: float  # m: how far the parts stand in front of table and backdrop
    distractors: bool  # a grey part and a beige cable in the background


DEFAULT_REALISTIC = RealisticSpec(
    light=LightSpec((-0.05, 0.07, 0.12), 1.0, 0.4, 0.05, 14.0, 0.006, 0.0, 50.0),
    sensor=SensorSpec(1.2, 0.05, 0.3, 0.6, 0.012, 0.03, 0),
    shadow_strength=0.45, shadow_softness=0.0015, shadow_depth=0.003, distractors=True)


@dataclass(frozen=True)
class TableSpec:
    top: float
    color: Color


@dataclass(frozen=True)
class ArmSpec:
    x: float
    palm_bottom: float
    palm_size: tuple[float, float]
    arm_width: float
    color: Color
    max_speed: float
    z_min: float
    z_max: float


@dataclass(frozen=True)
class StrainSpec:
    gain_per_pa: float
    max_strain: float
    curve_pa: tuple[float, ...] | None = None
    curve_strain: tuple[float, ...] | None = None

    def model(self) -> StrainModel:
        return StrainModel(self.gain_per_pa, self.max_strain, self.curve_pa, self.curve_strain)


@dataclass(frozen=True)
class FingerSpec:
    name: str
    base_x: float
    mount_angle: float  # rad: direction of chamber a, from image +X towards the camera
    color: Color
    length: float
    radius: float
    chamber_offset: float
    stiffness: float  # N/m: the compliant finger as a spring at its contact point
    strain: StrainSpec
    material: str = 'rubber'  # realistic look (materials.MATERIALS)

    @property
    def geometry(self) -> FingerGeometry:
        return FingerGeometry(self.length, self.chamber_offset)

    @property
    def chambers(self) -> tuple[str, str, str]:
        return tuple(f'{self.name}_{c}' for c in CHAMBER_SUFFIXES)  # type: ignore[return-value]


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    kind: str  # 'fixed' (never moves) or 'free' (slides vertically: gravity and friction)
    center: tuple[float, float]
    size: tuple[float, float]
    chamfer: float
    color: Color
    mass: float
    friction: float
    material: str = 'paint'  # realistic look (materials.MATERIALS; paint: its colour)
    shape: str = 'box'  # realistic look: box (flat face) or cylinder (axis vertical)


@dataclass(frozen=True)
class RandomizationSpec:
    position: float  # m, ± uniform shift of the gripper and of each object in X (fixed: Y too)
    size: float  # ± relative change of each object's size
    hue_deg: float  # ± shift of each colour's hue
    noise_std: tuple[float, float]  # range of the sensor noise


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    camera: CameraSpec
    render: RenderSpec
    table: TableSpec | None
    arm: ArmSpec
    fingers: tuple[FingerSpec, ...]
    objects: tuple[ObjectSpec, ...]
    randomization: RandomizationSpec
    seed: int = 0
    source: str = field(default='', compare=False)
    look: str = 'flat'
    realistic: RealisticSpec = DEFAULT_REALISTIC

    @property
    def tracked_names(self) -> tuple[str, ...]:
        """Every part with a colour of its own: fingers, then objects."""
        return tuple(f.name for f in self.fingers) + tuple(o.name for o in self.objects)

    @property
    def colors(self) -> dict[str, Color]:
        """RGB colour of every tracked part (for the tracker's colour ranges)."""
        parts: tuple[FingerSpec | ObjectSpec, ...] = (*self.fingers, *self.objects)
        return {p.name: p.color for p in parts}

    def color_ranges(self, hue_tolerance: int = 10, min_saturation: int = 90,
                     min_value: int = 60) -> dict[str, list[int]]:
        """Each part's colour as an OpenCV HSV range [h_lo, s_lo, v_lo, h_hi, s_hi, v_hi].

        H is 0..179 (h_lo > h_hi wraps through red), S and V 0..255: the ``color_range`` a
        colour tracker can be configured with. The tolerance leaves room for the shading
        and the noise of the renderer; the hues of two parts are at least 15 apart.
        """
        ranges = {}
        for name, color in self.colors.items():
            hue = round(_hsv(color)[0] * 180.0) % 180
            ranges[name] = [(hue - hue_tolerance) % 180, min_saturation, min_value,
                            (hue + hue_tolerance) % 180, 255, 255]
        return ranges

    def finger(self, name: str) -> FingerSpec:
        for finger in self.fingers:
            if finger.name == name:
                return finger
        raise KeyError(f'scenario {self.name!r} has no finger {name!r}')

    def object(self, name: str) -> ObjectSpec:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(f'scenario {self.name!r} has no object {name!r}')


# --------------------------------------------------------------------------- reading


class _Section:
    """One mapping of the YAML file: typed access, and an error for any key left unread."""

    def __init__(self, data: Any, where: str, source: str) -> None:
        self.where = where
        self.source = source
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            self.fail(f'must be a mapping, got {type(data).__name__}')
        self.data = dict(data)
        self.read: set[str] = set()

    def fail(self, message: str, key: str | None = None) -> None:
        at = f'{self.where}.{key}' if key and self.where else (key or self.where or '<top>')
        raise ScenarioError(f'{self.source}: {at}: {message}')

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = ...) -> Any:
        self.read.add(key)
        if key not in self.data:
            if default is ...:
                self.fail('missing', key)
            return default
        return self.data[key]

    def number(self, key: str, default: Any = ..., minimum: float | None = None,
               maximum: float | None = None, positive: bool = False) -> float:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(f'must be a number, got {value!r}', key)
        value = float(value)
        if not math.isfinite(value):
            self.fail(f'must be finite, got {value}', key)
        if positive and value <= 0.0:
            self.fail(f'must be positive, got {value}', key)
        if minimum is not None and value < minimum:
            self.fail(f'must be at least {minimum}, got {value}', key)
        if maximum is not None and value > maximum:
            self.fail(f'must be at most {maximum}, got {value}', key)
        return value

    def integer(self, key: str, default: Any = ..., minimum: int | None = None,
                maximum: int | None = None) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(f'must be an integer, got {value!r}', key)
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            self.fail(f'must be in [{minimum}, {maximum}], got {value}', key)
        return int(value)

    def text(self, key: str, default: Any = ...) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            self.fail(f'must be a string, got {value!r}', key)
        return value

    def vector(self, key: str, length: int, default: Any = ...) -> tuple[float, ...]:
        value = self.raw(key, default)
        if (not isinstance(value, (list, tuple)) or len(value) != length
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
            self.fail(f'must be a list of {length} numbers, got {value!r}', key)
        if not all(math.isfinite(float(v)) for v in value):
            self.fail(f'must be finite, got {value!r}', key)
        return tuple(float(v) for v in value)

    def color(self, key: str, default: Any = ...) -> Color:
        value = self.raw(key, default)
        if (not isinstance(value, (list, tuple)) or len(value) != 3
                or any(isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 255
                       for v in value)):
            self.fail(f'must be [r, g, b] with integers 0..255, got {value!r}', key)
        return (int(value[0]), int(value[1]), int(value[2]))

    def section(self, key: str, default: Any = ...) -> _Section:
        where = f'{self.where}.{key}' if self.where else key
        return _Section(self.raw(key, default), where, self.source)

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.read)
        if unknown:
            self.fail(f'unknown key(s) {", ".join(map(repr, unknown))}; known: '
                      f'{", ".join(sorted(self.read))}')


def _hsv(color: Color) -> tuple[float, float, float]:
    return colorsys.rgb_to_hsv(*(c / 255.0 for c in color))


def _strain(section: _Section, defaults: StrainSpec | None) -> StrainSpec:
    gain = section.number('gain_per_pa', defaults.gain_per_pa if defaults else 6.0e-7,
                          positive=True)
    max_strain = section.number('max_strain', defaults.max_strain if defaults else 0.1,
                                positive=True)
    curve_pa = defaults.curve_pa if defaults else None
    curve_strain = defaults.curve_strain if defaults else None
    if section.has('curve'):
        curve = section.section('curve')
        pa = curve.raw('pressure_pa')
        eps = curve.raw('strain')
        curve.done()
        for key, values in (('pressure_pa', pa), ('strain', eps)):
            if not isinstance(values, list) or any(
                    isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
                curve.fail('must be a list of numbers', key)
        curve_pa = tuple(float(v) for v in pa)
        curve_strain = tuple(float(v) for v in eps)
    section.done()
    spec = StrainSpec(gain, max_strain, curve_pa, curve_strain)
    try:
        spec.model()
    except ValueError as error:
        section.fail(str(error))
    return spec


_FINGER_KEYS = ('length', 'radius', 'chamber_offset', 'stiffness')


def _finger(name: str, section: _Section, defaults: dict[str, Any]) -> FingerSpec:
    if name not in FINGER_NAMES:
        section.fail(f'finger names are {", ".join(FINGER_NAMES)}')
    values = {key: section.number(key, defaults.get(key, ...), positive=True)
              for key in _FINGER_KEYS}
    if section.has('strain'):
        strain = _strain(section.section('strain'), defaults.get('strain'))
    elif defaults.get('strain') is not None:
        strain = defaults['strain']
    else:
        section.fail('missing (here or in finger_defaults)', 'strain')
    finger = FingerSpec(
        name=name,
        base_x=section.number('base_x'),
        mount_angle=math.radians(section.number('mount_angle_deg', 0.0)),
        color=section.color('color'),
        strain=strain,
        material=_material_name(section, 'rubber'),
        **values,
    )
    section.done()
    if finger.chamber_offset >= finger.radius:
        section.fail(f'chamber_offset ({finger.chamber_offset} m) must be smaller than the '
                     f'radius ({finger.radius} m)')
    theta_max = finger.geometry.bending_gain * strain.max_strain
    if theta_max > MAX_BENDING_ANGLE:
        section.fail(
            f'bends up to {math.degrees(theta_max):.0f}° at max_strain {strain.max_strain}; '
            'the model supports at most 90° (lower max_strain, or raise chamber_offset)'
        )
    return finger


def _object(name: str, section: _Section) -> ObjectSpec:
    if not _OBJECT_NAME.match(name) or name in FINGER_NAMES:
        section.fail('object names are lower-case identifiers other than the finger names')
    kind = section.text('kind')
    if kind not in OBJECT_KINDS:
        section.fail(f'must be one of {", ".join(OBJECT_KINDS)}, got {kind!r}', 'kind')
    center = section.vector('center', 2)
    size = section.vector('size', 2)
    if min(size) <= 0.0:
        section.fail(f'must be positive, got {list(size)}', 'size')
    chamfer = section.number('chamfer', 0.0, minimum=0.0)
    if chamfer > 0.5 * min(size):
        section.fail('must be at most half the smaller side', 'chamfer')
    free = kind == 'free'
    mass = section.number('mass', ... if free else 0.0, minimum=0.0, positive=free)
    friction = section.number('friction', ... if free else 0.0, minimum=0.0)
    shape = section.text('shape', 'box')
    if shape not in OBJECT_SHAPES:
        section.fail(f'must be one of {", ".join(OBJECT_SHAPES)}, got {shape!r}', 'shape')
    obj = ObjectSpec(name, kind, (center[0], center[1]), (size[0], size[1]), chamfer,
                     section.color('color'), mass, friction, _material_name(section, 'paint'),
                     shape)
    section.done()
    return obj


def _material_name(section: _Section, default: str) -> str:
    name = section.text('material', default)
    if name not in MATERIALS:
        section.fail(f'must be one of {", ".join(MATERIALS)}, got {name!r}', 'material')
    return name


def _realistic(section: _Section) -> RealisticSpec:
    """The ``realistic`` section: every key optional (defaults: :data:`DEFAULT_REALISTIC`)."""
    base = DEFAULT_REALISTIC
    lit = section.section('light', {})
    position = lit.vector('position', 3, list(base.light.position))
    if position[2] <= 0.0:
        lit.fail('the light must be in front of the scene (Z > 0)', 'position')
    light = LightSpec(
        position=(position[0], position[1], position[2]),
        intensity=lit.number('intensity', base.light.intensity, minimum=0.0, maximum=4.0),
        ambient=lit.number('ambient', base.light.ambient, minimum=0.0, maximum=2.0),
        drift=lit.number('drift', base.light.drift, minimum=0.0, maximum=0.5),
        drift_period=lit.number('drift_period', base.light.drift_period, positive=True),
        wander=lit.number('wander', base.light.wander, minimum=0.0, maximum=0.1),
        flicker=lit.number('flicker', base.light.flicker, minimum=0.0, maximum=0.5),
        mains_hz=lit.number('mains_hz', base.light.mains_hz, positive=True))
    lit.done()
    sen = section.section('sensor', {})
    quality = sen.integer('jpeg_quality', base.sensor.jpeg_quality, 0, 100)
    sensor = SensorSpec(
        read_noise=sen.number('read_noise', base.sensor.read_noise, minimum=0.0, maximum=64.0),
        shot_noise=sen.number('shot_noise', base.sensor.shot_noise, minimum=0.0, maximum=4.0),
        vignetting=sen.number('vignetting', base.sensor.vignetting, minimum=0.0, maximum=0.9),
        defocus_sigma=sen.number('defocus_sigma', base.sensor.defocus_sigma, minimum=0.0,
                                 maximum=5.0),
        exposure=sen.number('exposure', base.sensor.exposure, minimum=0.0, maximum=0.2),
        auto_exposure=sen.number('auto_exposure', base.sensor.auto_exposure, minimum=0.0,
                                 maximum=0.5),
        jpeg_quality=quality)
    sen.done()
    shade = section.section('shadows', {})
    spec = RealisticSpec(
        light=light, sensor=sensor,
        shadow_strength=shade.number('strength', base.shadow_strength, minimum=0.0,
                                     maximum=1.0),
        shadow_softness=shade.number('softness', base.shadow_softness, minimum=0.0,
                                     maximum=0.02),
        shadow_depth=shade.number('depth', base.shadow_depth, minimum=0.0, maximum=0.05),
        distractors=section.raw('distractors', base.distractors))
    shade.done()
    if not isinstance(spec.distractors, bool):
        section.fail(f'must be true or false, got {spec.distractors!r}', 'distractors')
    section.done()
    return spec


def parse_scenario(data: Any, source: str = '<scenario>') -> Scenario:
    """A :class:`Scenario` from already-parsed YAML; raises :class:`ScenarioError`."""
    top = _Section(data, '', source)
    name = top.text('name')
    description = top.text('description', '')

    cam = top.section('camera', {})
    camera = CameraSpec(cam.integer('width', 640, 16, 8192), cam.integer('height', 480, 16, 8192),
                        cam.number('pixels_per_metre', 4000.0, positive=True),
                        cam.number('distance', 0.16, positive=True))
    cam.done()

    ren = top.section('render', {})
    render = RenderSpec(
        background_top=ren.color('background_top', [34, 36, 42]),
        background_bottom=ren.color('background_bottom', [52, 54, 60]),
        noise_std=ren.number('noise_std', 2.0, minimum=0.0, maximum=64.0),
        blur_sigma=ren.number('blur_sigma', 0.0, minimum=0.0, maximum=20.0),
        shading=ren.number('shading', 0.2, minimum=0.0, maximum=0.6),
        lighting_drift=ren.number('lighting_drift', 0.0, minimum=0.0, maximum=0.5),
        drift_period=ren.number('drift_period', 10.0, positive=True),
    )
    ren.done()

    table: TableSpec | None = None
    if top.raw('table', None) is not None:
        tab = top.section('table')
        table = TableSpec(tab.number('top'), tab.color('color', [84, 84, 88]))
        tab.done()

    arm_section = top.section('arm')
    palm_size = arm_section.vector('palm_size', 2)
    z_range = arm_section.vector('z_range', 2, [-0.005, 0.04])
    arm = ArmSpec(
        x=arm_section.number('x', 0.0),
        palm_bottom=arm_section.number('palm_bottom'),
        palm_size=(palm_size[0], palm_size[1]),
        arm_width=arm_section.number('arm_width', 0.016, positive=True),
        color=arm_section.color('color', [128, 128, 128]),
        max_speed=arm_section.number('max_speed', 0.02, positive=True),
        z_min=z_range[0],
        z_max=z_range[1],
    )
    arm_section.done()
    if min(arm.palm_size) <= 0.0:
        arm_section.fail('must be positive', 'palm_size')
    if not arm.z_min <= 0.0 <= arm.z_max:
        arm_section.fail(f'must contain 0 (the start), got {list(z_range)}', 'z_range')

    defaults_section = top.section('finger_defaults', {})
    defaults: dict[str, Any] = {}
    for key in _FINGER_KEYS:
        if defaults_section.has(key):
            defaults[key] = defaults_section.number(key, positive=True)
    defaults['strain'] = (_strain(defaults_section.section('strain'), None)
                          if defaults_section.has('strain') else None)
    defaults_section.done()

    fingers_section = top.section('fingers')
    fingers = tuple(_finger(str(n), fingers_section.section(n), defaults)
                    for n in list(fingers_section.data))
    if not fingers:
        fingers_section.fail('at least one finger is needed')
    objects_section = top.section('objects', {})
    objects = tuple(_object(str(n), objects_section.section(n))
                    for n in list(objects_section.data))

    rnd = top.section('randomization', {})
    noise_range = rnd.vector('noise_std', 2, [render.noise_std, render.noise_std])
    randomization = RandomizationSpec(
        position=rnd.number('position', 0.002, minimum=0.0),
        size=rnd.number('size', 0.1, minimum=0.0, maximum=0.5),
        hue_deg=rnd.number('hue_deg', 6.0, minimum=0.0, maximum=30.0),
        noise_std=(noise_range[0], noise_range[1]),
    )
    rnd.done()
    if not 0.0 <= noise_range[0] <= noise_range[1]:
        rnd.fail('must be [low, high] with 0 ≤ low ≤ high', 'noise_std')
    look = top.text('look', 'flat')
    if look not in LOOKS:
        top.fail(f'must be one of {", ".join(LOOKS)}, got {look!r}', 'look')
    realistic = _realistic(top.section('realistic', {}))
    top.done()

    scenario = Scenario(name, description, camera, render, table, arm, fingers, objects,
                        randomization, 0, source, look, realistic)
    problem = color_problems(scenario)
    if problem:
        raise ScenarioError(f'{source}: {problem}')
    for obj in objects:
        if obj.kind == 'free' and table is not None:
            bottom = obj.center[1] - 0.5 * obj.size[1]
            if bottom < table.top - 1e-9:
                raise ScenarioError(
                    f'{source}: objects.{obj.name}: its bottom ({bottom:.4f} m) is below the '
                    f'table top ({table.top:.4f} m)'
                )
    return scenario


def color_problems(scenario: Scenario) -> str | None:
    """Why the colours would not let a colour tracker tell the parts apart, or None."""
    neutral = {'render.background_top': scenario.render.background_top,
               'render.background_bottom': scenario.render.background_bottom,
               'arm.color': scenario.arm.color}
    if scenario.table is not None:
        neutral['table.color'] = scenario.table.color
    for key, color in neutral.items():
        if _hsv(color)[1] > MAX_NEUTRAL_SATURATION:
            return f'{key}: {list(color)} must be neutral (saturation ≤ {MAX_NEUTRAL_SATURATION})'
    hues: list[tuple[str, float]] = []
    for name, color in scenario.colors.items():
        hue, saturation, value = _hsv(color)
        if saturation < MIN_SATURATION or value < MIN_VALUE:
            return (f'{name}.color: {list(color)} must be a saturated colour (HSV saturation ≥ '
                    f'{MIN_SATURATION}, value ≥ {MIN_VALUE}); got {saturation:.2f}, {value:.2f}')
        hues.append((name, 360.0 * hue))
    for i, (name_a, hue_a) in enumerate(hues):
        for name_b, hue_b in hues[i + 1:]:
            separation = abs((hue_a - hue_b + 180.0) % 360.0 - 180.0)
            if separation < MIN_HUE_SEPARATION_DEG:
                return (f'{name_a} and {name_b} have hues {separation:.0f}° apart; a colour '
                        f'tracker needs ≥ {MIN_HUE_SEPARATION_DEG:.0f}°')
    return None


# --------------------------------------------------------------------------- finding


def scenario_directories() -> list[Path]:
    """Where scenarios are looked up by name: the installed share, then the source tree."""
    directories: list[Path] = []
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )

        # Not installed, or no workspace sourced (no AMENT_PREFIX_PATH): the source tree only.
        with contextlib.suppress(PackageNotFoundError, OSError):
            directories.append(Path(get_package_share_directory('fma_sim_camera')) / 'scenarios')
    except ImportError:  # pragma: no cover - ament_index_python ships with every ROS install
        pass
    directories.append(Path(__file__).resolve().parents[1] / 'scenarios')
    return [d for d in directories if d.is_dir()]


def available_scenarios() -> list[str]:
    names: set[str] = set()
    for directory in scenario_directories():
        names.update(p.stem for p in directory.glob('*.yaml'))
    return sorted(names)


def scenario_path(name_or_path: str | Path) -> Path:
    """The file of a scenario given by name (``touch``) or by path; ScenarioError if none."""
    text = str(name_or_path).strip()
    if not text:
        raise ScenarioError('no scenario given: use a name '
                            f'({", ".join(available_scenarios())}) or a path to a YAML file')
    candidate = Path(text).expanduser()
    if '/' in text or candidate.suffix in ('.yaml', '.yml'):
        if not candidate.is_file():
            raise ScenarioError(f'scenario file {text} does not exist')
        return candidate
    for directory in scenario_directories():
        path = directory / f'{text}.yaml'
        if path.is_file():
            return path
    raise ScenarioError(f'no scenario named {text!r}; known: '
                        f'{", ".join(available_scenarios()) or "(none installed)"}; '
                        'or give a path to a YAML file')


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario by name or path (no randomisation)."""
    path = scenario_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as error:
        raise ScenarioError(f'cannot read scenario {path}: {error.strerror}') from None
    except yaml.YAMLError as error:
        raise ScenarioError(f'scenario {path} is not valid YAML: {error}') from None
    return parse_scenario(data, str(path))


# --------------------------------------------------------------------------- variants


def _shift_hue(color: Color, degrees: float) -> Color:
    h, s, v = _hsv(color)
    r, g, b = colorsys.hsv_to_rgb((h + degrees / 360.0) % 1.0, s, v)
    return (round(r * 255), round(g * 255), round(b * 255))


def _draw_variant(base: Scenario, rng: np.random.Generator, seed: int) -> Scenario:
    spec = base.randomization

    def jitter(span: float) -> float:
        return float(rng.uniform(-span, span))

    gripper_dx = jitter(spec.position)
    arm = replace(base.arm, x=base.arm.x + gripper_dx)
    fingers = tuple(replace(f, base_x=f.base_x + gripper_dx,
                            color=_shift_hue(f.color, jitter(spec.hue_deg)))
                    for f in base.fingers)
    objects = []
    for obj in base.objects:
        scale = 1.0 + jitter(spec.size)
        width, height = obj.size[0] * scale, obj.size[1] * scale
        x = obj.center[0] + jitter(spec.position)
        if obj.kind == 'free':
            # Stays standing where it stood: same bottom.
            y = obj.center[1] - 0.5 * obj.size[1] + 0.5 * height
        else:
            y = obj.center[1] + jitter(spec.position)
        objects.append(replace(obj, center=(x, y), size=(width, height),
                               chamfer=obj.chamfer * scale,
                               color=_shift_hue(obj.color, jitter(spec.hue_deg))))
    render = replace(base.render, noise_std=float(rng.uniform(*spec.noise_std)))
    return replace(base, arm=arm, fingers=fingers, objects=tuple(objects), render=render,
                   seed=seed)


def randomized(base: Scenario, seed: int,
               accept: Callable[[Scenario], str | None] | None = None,
               attempts: int = 50) -> Scenario:
    """The variant of ``base`` for ``seed`` (seed 0 is ``base`` itself).

    Shifts the gripper and the objects, scales the objects, turns the hues and draws the
    noise level, within ``base.randomization``. ``accept`` returns why a variant cannot be
    used (or None); a rejected draw is redrawn from the same seeded stream, so a seed always
    gives the same variant.
    """
    if seed < 0:
        raise ScenarioError(f'seed must be ≥ 0, got {seed}')
    if seed == 0:
        return base
    rng = np.random.default_rng(seed)
    reason = None
    for _ in range(attempts):
        variant = _draw_variant(base, rng, seed)
        reason = color_problems(variant) or (accept(variant) if accept else None)
        if reason is None:
            return variant
    raise ScenarioError(f'{base.source}: no valid variant for seed {seed} in {attempts} draws '
                        f'(last problem: {reason}); reduce the randomization ranges')
