"""The simulated world, headless: pressures and an arm height in, camera frames and truth out.

    from fma_sim_camera.world import World

    world = World.from_scenario('grasp_extract', seed=0)
    frame = world.step(1 / 30, {'finger1_a': 60e3, 'finger2_a': 60e3}, z=0.0)
    frame.image        # (480, 640, 3) uint8 RGB
    frame.truth        # {'finger1': (N, 2) polygon in pixels, ..., 'bolt': ...}
    frame.state        # arm height, finger poses and contacts, object positions
    world.advance(1 / 30, z=0.01)   # the physics alone, no image (faster)

Each :meth:`World.step` moves the arm towards its Z command (speed-limited), moves free
objects under gravity and finger friction, bends every finger as far as the objects let it
(:mod:`physics`) and renders the frame (:mod:`render`). Polygons are in the image (x right,
y down, pixels), in the winding of :mod:`geometry` (object on the left, screen
counter-clockwise, negative shoelace sum), first point not repeated.

No ROS here: the camera node and other packages' tests drive the same class.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
import math
from pathlib import Path

import numpy as np

from fma_sim_camera.kinematics import FingerPose
from fma_sim_camera.physics import (
    FingerState,
    FreeObjectState,
    arm_target_step,
    blocked_motion,
    solve_finger,
    step_free_object,
)
from fma_sim_camera.projection import Projection
from fma_sim_camera.realistic.distractors import place_distractors
from fma_sim_camera.realistic.materials import TABLE as TABLE_MATERIAL
from fma_sim_camera.realistic.materials import material
from fma_sim_camera.realistic.renderer import Part, RealisticRenderer
from fma_sim_camera.render import Layer, Renderer
from fma_sim_camera.scenario import (
    LOOKS,
    FingerSpec,
    Scenario,
    ScenarioError,
    load_scenario,
    randomized,
)
from fma_sim_camera.scene import SceneGeometry
from grasp_common.chambers import CHAMBER_NAMES
from grasp_common.collision import outline_distance, polygons_overlap
from grasp_common.polygons import bounding_box, boxes_apart

#: Name of the table in :attr:`physics.Contact.obstacle` (not a valid object name).
TABLE = '<table>'


@dataclass(frozen=True)
class WorldState:
    time: float  # s of simulated time
    frame_index: int
    arm_z: float  # m above the start, up positive
    arm_target: float  # m, the Z command (clamped to the arm's range)
    arm_blocked: bool  # the arm stopped short of where its speed allowed
    pressures: dict[str, float]  # Pa, every chamber
    fingers: dict[str, FingerState]
    object_centers: dict[str, tuple[float, float]]  # m, world X, Y
    free_objects: dict[str, FreeObjectState]


@dataclass(frozen=True)
class Frame:
    image: np.ndarray  # (H, W, 3) uint8, RGB
    truth: dict[str, np.ndarray]  # name -> (N, 2) float polygon, pixels
    state: WorldState

    @property
    def time(self) -> float:
        return self.state.time

    @property
    def index(self) -> int:
        return self.state.frame_index


def scenario_variant(scenario: str | Path | Scenario, seed: int = 0,
                     image_size: tuple[int, int] | None = None) -> Scenario:
    """The scenario (by name, path or value) randomised for ``seed``, checked for geometry."""
    base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)

    def problems(candidate: Scenario) -> str | None:
        return SceneGeometry(candidate, _projection(candidate, image_size)).rest_problems()

    return randomized(base, int(seed), accept=problems)


def _projection(scenario: Scenario, image_size: tuple[int, int] | None) -> Projection:
    camera = scenario.camera
    projection = Projection(camera.width, camera.height, camera.pixels_per_metre,
                            camera.distance)
    if image_size is not None and tuple(image_size) != (camera.width, camera.height):
        projection = projection.scaled_to(int(image_size[0]), int(image_size[1]))
    return projection


def _contact_hint(previous: FingerState | None, strains: np.ndarray) -> float | None:
    """Share of ``strains`` that reaches the strain magnitude of the last contact."""
    if previous is None or previous.contact.obstacle is None:
        return None
    reached = previous.contact.fraction * float(np.linalg.norm(previous.strains))
    wanted = float(np.linalg.norm(strains))
    return reached / wanted if wanted > 0.0 else None


class World:
    """One simulated set-up: a gripper on an arm, its fingers, objects and a camera."""

    def __init__(self, scenario: Scenario, image_size: tuple[int, int] | None = None,
                 noise_seed: int | None = None) -> None:
        self.scenario = scenario
        self.projection = _projection(scenario, image_size)
        self.scene = SceneGeometry(scenario, self.projection)
        problem = self.scene.rest_problems()
        if problem:
            raise ScenarioError(f'{scenario.source or scenario.name}: {problem}')
        seed = scenario.seed if noise_seed is None else int(noise_seed)
        self.renderer: Renderer | RealisticRenderer
        if scenario.look == 'realistic':
            self.renderer = RealisticRenderer(
                scenario.realistic, self.projection.width, self.projection.height,
                self.projection.pixels_per_metre, seed, self._static_parts(seed))
        else:
            self.renderer = Renderer(scenario.render, self.projection.width,
                                     self.projection.height, seed)
        self._rest_fingers = {
            f.name: self.scene.finger_polygon(f, FingerPose(0.0, 0.0, f.length), 0.0)
            for f in scenario.fingers
        }
        self._table = self.scene.table_polygon()
        self._strain_models = {f.name: f.strain.model() for f in scenario.fingers}
        self._solved: dict[str, tuple[object, np.ndarray, FingerState]] = {}
        self.reset()

    @classmethod
    def from_scenario(cls, scenario: str | Path | Scenario = 'touch', seed: int = 0,
                      image_size: tuple[int, int] | None = None,
                      look: str | None = None) -> World:
        """A world for a scenario name (``touch``, ``grasp_extract``, ``slip``), path or value.

        ``seed`` 0 is the scenario as written; any other seed a randomised variant of it
        (positions, sizes, colours, noise), the same for the same seed. The sensor noise is
        seeded with it too. ``image_size`` is (width, height); the view scales to fit.
        ``look`` (``flat`` or ``realistic``) overrides the scenario's own.
        """
        variant = scenario_variant(scenario, seed, image_size)
        if look is not None and look != '':
            if look not in LOOKS:
                raise ScenarioError(f'look must be one of {", ".join(LOOKS)}, got {look!r}')
            variant = replace(variant, look=look)
        return cls(variant, image_size, seed)

    # ---------------------------------------------------------------- inputs
    @property
    def chamber_names(self) -> tuple[str, ...]:
        """All nine chamber names (chambers of fingers the scenario lacks are ignored)."""
        return CHAMBER_NAMES

    @property
    def tracked_names(self) -> tuple[str, ...]:
        return self.scenario.tracked_names

    def set_pressures(self, pressures: Mapping[str, float]) -> None:
        """Set measured chamber pressures (Pa) by name; unnamed chambers keep theirs.

        Raises ``ValueError`` for an unknown name or a value that is not a finite number,
        leaving every pressure unchanged.
        """
        update: dict[str, float] = {}
        for name, value in pressures.items():
            if name not in self._pressures:
                raise ValueError(f'unknown chamber {name!r}; chambers are '
                                 f'{", ".join(CHAMBER_NAMES)}')
            try:
                pressure = float(value)
            except (TypeError, ValueError):
                raise ValueError(f'pressure of {name} is not a number: {value!r}') from None
            if not math.isfinite(pressure):
                raise ValueError(f'pressure of {name} is {pressure}; it must be finite')
            update[name] = pressure
        self._pressures.update(update)

    def set_z_target(self, z: float) -> None:
        """Set the arm's Z command (m above the start, up positive)."""
        z = float(z)
        if not math.isfinite(z):
            raise ValueError(f'arm Z command is {z}; it must be finite')
        self._z_target = z

    # ---------------------------------------------------------------- stepping
    def reset(self) -> None:
        """Back to the start: pressures zero, arm at 0, objects where the scenario puts them."""
        self._pressures = dict.fromkeys(CHAMBER_NAMES, 0.0)
        self._z = 0.0
        self._z_target = 0.0
        self._arm_blocked = False
        self._time = 0.0
        self._index = 0
        self._centers = {o.name: o.center for o in self.scenario.objects}
        self._free = {o.name: FreeObjectState(o.center[1], 0.0, False)
                      for o in self.scenario.objects if o.kind == 'free'}
        self._fingers: dict[str, FingerState] = {}
        self._fingers = self._solve_fingers()

    def step(self, dt: float, pressures: Mapping[str, float] | None = None,
             z: float | None = None) -> Frame:
        """Advance ``dt`` seconds with these pressures (Pa, by chamber name) and Z command,
        and return the new frame (image, truth and state)."""
        self.advance(dt, pressures, z)
        return self.frame()

    def advance(self, dt: float, pressures: Mapping[str, float] | None = None,
                z: float | None = None) -> WorldState:
        """:meth:`step` without rendering: the physics only (for fast headless tests)."""
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f'dt must be a positive number of seconds, got {dt}')
        if pressures is not None:
            self.set_pressures(pressures)
        if z is not None:
            self.set_z_target(z)
        arm = self.scenario.arm
        z_old = self._z
        z_next = arm_target_step(z_old, self._z_target, dt, arm)
        z_new = blocked_motion(z_old, z_next, self._arm_collides) if z_next != z_old else z_old
        self._arm_blocked = abs(z_new - z_next) > 1e-12
        self._z = z_new
        self._move_free_objects(dt, (z_new - z_old) / dt, z_new - z_old)
        self._fingers = self._solve_fingers()
        self._time += dt
        self._index += 1
        return self.state()

    def frame(self) -> Frame:
        """The current state as the camera sees it (rendering does not advance time)."""
        return Frame(self.render(), self.truth(), self.state())

    def _arm_collides(self, z: float) -> bool:
        """Would the palm or a straight finger at arm height ``z`` enter an object or table?"""
        dy = -self.projection.pixels(z)
        parts = [self.scene.palm_polygon(z)]
        offset = np.array([0.0, dy])
        parts += [polygon + offset for polygon in self._rest_fingers.values()]
        obstacles = list(self._object_polygons().values())
        if self._table is not None:
            obstacles.append(self._table)
        return any(polygons_overlap(p, o) for p in parts for o in obstacles)

    def _move_free_objects(self, dt: float, arm_velocity: float, arm_dz: float) -> None:
        shift = (0.0, -self.projection.pixels(arm_dz))
        fingers_now = [f.polygon + shift for f in self._fingers.values()]
        for name, state in self._free.items():
            obj = self.scenario.object(name)
            contacts = [f.contact for f in self._fingers.values() if f.contact.obstacle == name]
            lowest = (self.scenario.table.top + 0.5 * obj.size[1]
                      if self.scenario.table is not None else obj.center[1])
            new = step_free_object(obj, state, contacts, arm_velocity, dt, lowest)
            if new.center_y < state.center_y:
                # Falling: it lands on a finger in its way rather than pass through it.
                def collides(y: float, obj=obj) -> bool:
                    shape = self.scene.object_polygon(obj, y)
                    return any(polygons_overlap(shape, f) for f in fingers_now)

                if not collides(state.center_y):
                    landed = blocked_motion(state.center_y, new.center_y, collides)
                    if landed != new.center_y:
                        new = FreeObjectState(landed, 0.0, False)
            self._free[name] = new
            self._centers[name] = (obj.center[0], new.center_y)

    def _object_polygons(self) -> dict[str, np.ndarray]:
        return {o.name: self.scene.object_polygon(o, self._centers[o.name][1])
                for o in self.scenario.objects}

    def _solve_fingers(self) -> dict[str, FingerState]:
        """Every finger's shape and contact, reusing the last answer when nothing changed.

        Fingers are solved in order; each one stops at the objects, the table and the
        fingers around it (those solved this step where they are now, the others where they
        were), so fingers never pass through each other either. A finger's answer depends
        only on its strains and on the obstacles within its reach relative to its base, so a
        finger holding a bolt that rises with it is not solved again, only moved.
        """
        obstacles = self._object_polygons()
        if self._table is not None:
            obstacles[TABLE] = self._table
        fingers: dict[str, FingerState] = {}
        for finger in self.scenario.fingers:
            others = {n: f.polygon for n, f in {**self._fingers, **fingers}.items()
                      if n != finger.name}
            chambers = [self._pressures[c] for c in finger.chambers]
            strains = self._strain_models[finger.name].strain(np.asarray(chambers))
            base = self.scene.finger_base(finger, self._z)
            reach = self._reach_box(finger, base)
            near = {n: p for n, p in {**obstacles, **others}.items()
                    if not boxes_apart(bounding_box(p), reach)}
            key = (strains.tobytes(), tuple(
                (n, np.round(p - base, 6).tobytes()) for n, p in sorted(near.items())))
            cached = self._solved.get(finger.name)
            if cached is not None and cached[0] == key:
                state = cached[2]
                fingers[finger.name] = replace(state, polygon=state.polygon + (base - cached[1]))
                continue
            solved = solve_finger(self.scene, finger, strains, self._z, near,
                                  _contact_hint(self._fingers.get(finger.name), strains))
            self._solved[finger.name] = (key, base, solved)
            fingers[finger.name] = solved
        return fingers

    def _reach_box(self, finger: FingerSpec, base: np.ndarray) -> tuple[float, ...]:
        """A box around everything the finger can touch from ``base`` (pixels)."""
        reach = self.projection.pixels(
            finger.length * (1.0 + finger.strain.max_strain) + finger.radius) + 2.0
        return (base[0] - reach, base[1] - reach, base[0] + reach, base[1] + reach)

    # ---------------------------------------------------------------- outputs
    def state(self) -> WorldState:
        return WorldState(
            time=self._time,
            frame_index=self._index,
            arm_z=self._z,
            arm_target=min(max(self._z_target, self.scenario.arm.z_min),
                           self.scenario.arm.z_max),
            arm_blocked=self._arm_blocked,
            pressures=dict(self._pressures),
            fingers=dict(self._fingers),
            object_centers=dict(self._centers),
            free_objects=dict(self._free),
        )

    def truth(self) -> dict[str, np.ndarray]:
        """True outline of every finger and object, in pixels (fingers first)."""
        outlines = {name: f.polygon.copy() for name, f in self._fingers.items()}
        outlines.update({n: p.copy() for n, p in self._object_polygons().items()})
        return outlines

    def distance(self, a: str, b: str) -> float:
        """Distance in pixels between the true outlines of two parts (0 when touching)."""
        truth = self.truth()
        return outline_distance(truth[a], truth[b])

    def layers(self) -> list[Layer]:
        """What the camera sees, back to front: table, objects, arm, palm, fingers.

        The fingers hang below the palm's lower edge and nothing reaches the palm or the
        arm, so only the order of what overlaps matters; this one puts the parts that
        move least first, where the renderer keeps them composited while they stay put
        (the palm and arm while the fingers squeeze).
        """
        layers: list[Layer] = []
        if self._table is not None and self.scenario.table is not None:
            layers.append(Layer(self._table, self.scenario.table.color, shaded=False))
        polygons = self._object_polygons()
        layers += [Layer(polygons[o.name], o.color) for o in self.scenario.objects]
        arm = self.scenario.arm
        layers.append(Layer(self.scene.arm_polygon(self._z), arm.color))
        layers.append(Layer(self.scene.palm_polygon(self._z), arm.color))
        layers += [Layer(self._fingers[f.name].polygon, f.color) for f in self.scenario.fingers]
        return layers

    def parts(self) -> list[Part]:
        """The moving parts for the realistic look, back to front, with their materials.

        Objects, then the gripper (arm, palm, fingers). A cylinder object's axis runs down
        its middle, end to end (flat ends); a finger's is its centre line, base to tip; the
        arm's runs up from the palm, so its texture moves with it.
        """
        scale = self.projection.pixels_per_metre
        parts: list[Part] = []
        polygons = self._object_polygons()
        for obj in self.scenario.objects:
            polygon = polygons[obj.name]
            stuff = material(obj.material, obj.color)
            lo, hi = polygon.min(axis=0), polygon.max(axis=0)
            if obj.shape == 'cylinder':
                cx = 0.5 * (lo[0] + hi[0])
                axis = np.array([[cx, lo[1]], [cx, hi[1]]])
                parts.append(Part(obj.name, polygon, stuff, axis=axis,
                                  radius=0.5 * obj.size[0] * scale))
            else:
                parts.append(Part(obj.name, polygon, stuff, radius=3.0,
                                  anchor=(float(lo[0]), float(lo[1]))))
        arm = self.scenario.arm
        aluminium = material('aluminium')
        arm_polygon = self.scene.arm_polygon(self._z)
        x = float(arm_polygon[:, 0].mean())
        top_of_palm = float(arm_polygon[:, 1].max())
        parts.append(Part('arm', arm_polygon, aluminium, gripper=True,
                          axis=np.array([[x, top_of_palm], [x, -10.0]]),
                          radius=0.5 * arm.arm_width * scale))
        palm = self.scene.palm_polygon(self._z)
        parts.append(Part('palm', palm, aluminium, gripper=True, radius=3.0,
                          anchor=(float(palm[:, 0].min()), float(palm[:, 1].min()))))
        for finger in self.scenario.fingers:
            state = self._fingers[finger.name]
            axis = self.scene.finger_centre_pixels(finger, state.pose, self._z)
            radius = finger.radius * scale
            longest = self.projection.pixels(finger.length * (1.0 + finger.strain.max_strain))
            parts.append(Part(finger.name, state.polygon, material(finger.material), gripper=True,
                              axis=axis, radius=radius,
                              texture_size=(int(2 * radius) + 6, int(longest + radius) + 8)))
        return parts

    def _static_parts(self, seed: int) -> list[Part]:
        """What never moves in the realistic look: the table and the distractors."""
        parts: list[Part] = []
        table_top = None
        table = self.scene.table_polygon()
        if table is not None:
            table_top = float(table[:, 1].min())
            parts.append(Part('table', table, TABLE_MATERIAL, radius=0.0,
                              anchor=(0.0, table_top), casts_shadow=False))
        if self.scenario.realistic.distractors:
            scale = self.projection.pixels_per_metre
            radius = max(f.radius for f in self.scenario.fingers) * scale
            parts += place_distractors(self.projection.width, self.projection.height,
                                       self._workspace_box(), table_top, scale, radius, seed)
        return parts

    def _workspace_box(self) -> tuple[float, float, float, float]:
        """A box round everything a tracked part can reach: the gripper over its whole
        range of heights, the fingers fully bent, the objects lifted as far as the arm goes."""
        arm = self.scenario.arm
        boxes = []
        for z in (arm.z_min, arm.z_max):
            boxes.append(bounding_box(self.scene.palm_polygon(z)))
            for finger in self.scenario.fingers:
                # An arc of length L bent by θ ≤ 90° reaches L (1 − cos θ) / θ ≤ 2L/π sideways.
                x, y = self.scene.finger_base(finger, z)
                length = self.projection.pixels(finger.length * (1.0 + finger.strain.max_strain))
                radius = self.projection.pixels(finger.radius)
                side = 2.0 * length / math.pi + radius
                boxes.append((x - side, y, x + side, y + length + radius))
        lift = self.projection.pixels(arm.z_max - arm.z_min)
        for obj in self.scenario.objects:
            x0, y0, x1, y1 = bounding_box(self.scene.object_polygon(obj))
            boxes.append((x0, y0 - lift, x1, y1))
        return (min(b[0] for b in boxes), min(b[1] for b in boxes),
                max(b[2] for b in boxes), max(b[3] for b in boxes))

    def render(self) -> np.ndarray:
        if isinstance(self.renderer, RealisticRenderer):
            return self.renderer.render(self.parts(), self._time, self._index)
        return self.renderer.render(self.layers(), self._time, self._index)

    @property
    def time(self) -> float:
        return self._time

    @property
    def frame_index(self) -> int:
        return self._index

    @property
    def arm_z(self) -> float:
        return self._z

    def camera_matrix(self) -> np.ndarray:
        """The pinhole K that matches the rendered view."""
        return self.projection.intrinsics()
