"""Contact, friction and the arm: what keeps the simulated fingers out of the objects.

* A finger never passes through an obstacle (an object, the table, another finger). Its
  shape is the constant-curvature pose of the strains t·ε, where ε are the strains its
  pressures ask for and t ∈ [0, 1] the share it actually reaches: the largest multiple of
  10⁻⁴ whose silhouette overlaps nothing (first overlap found on a coarse scan, or by
  galloping from the last frame's contact, then bisection), so the outlines end up about
  0.02 px apart.
* The pressure beyond what was needed to reach the surface becomes a normal force: the
  compliant finger is a spring of stiffness k at its contact point, compressed by how far
  that point would have gone past the surface along the contact normal:
  F = k · max(0, (P_free − P_contact)·n).
* A free object (the bolt) stays upright and moves only vertically. It sticks to the
  fingers while the friction of the two sides, μ·2·min(F_left, F_right), holds its weight
  m·g; otherwise it slides with kinetic friction and falls back to the table.
* The arm follows its Z command at a limited speed and stops where the palm or a straight
  finger would enter an object or the table.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
import math

import numpy as np

from fma_sim_camera.kinematics import FingerPose, forward
from fma_sim_camera.scenario import GRAVITY, ArmSpec, FingerSpec, ObjectSpec
from fma_sim_camera.scene import SceneGeometry
from grasp_common.collision import closest_points, polygons_overlap

COARSE_STEPS = 8
#: The search stops when the share t at contact is known to this: about 0.02 px at the tip.
T_TOLERANCE = 1e-4
#: The shares t the search tries are the multiples k·T_TOLERANCE, k = 0..STEPS.
STEPS = round(1.0 / T_TOLERANCE)


@dataclass(frozen=True)
class Contact:
    """How a finger meets the world: ``obstacle`` is None when it moves freely."""

    obstacle: str | None = None
    fraction: float = 1.0  # share t of the commanded strains the finger reached
    force: float = 0.0  # N, along ``normal``
    normal: tuple[float, float] = (0.0, 0.0)  # unit vector (image x, y) finger → obstacle

    @property
    def push_x(self) -> float:
        """Horizontal part of the force on the obstacle (N, + towards image right)."""
        return self.force * self.normal[0]


@dataclass(frozen=True)
class FingerState:
    pose: FingerPose  # the pose it reached
    free_pose: FingerPose  # the pose its pressures ask for
    strains: tuple[float, float, float]  # the chamber strains its pressures ask for
    polygon: np.ndarray  # silhouette in the image
    contact: Contact


def _triple(strains: np.ndarray) -> tuple[float, float, float]:
    return (float(strains[0]), float(strains[1]), float(strains[2]))


def _first_overlap(polygon: np.ndarray, obstacles: Mapping[str, np.ndarray]) -> str | None:
    for name, shape in obstacles.items():
        if polygons_overlap(polygon, shape):
            return name
    return None


def solve_finger(
    scene: SceneGeometry,
    finger: FingerSpec,
    strains: np.ndarray,
    z: float,
    obstacles: Mapping[str, np.ndarray],
    hint: float | None = None,
) -> FingerState:
    """The finger's shape and contact force for the strains its pressures ask for.

    The share reached is k·T_TOLERANCE for the largest k whose shape is clear of every
    obstacle while shape k + 1 is not, found over the integers k: from ``hint`` (a guess of
    the share at contact, from the previous frame) by galloping away from it until the
    contact is bracketed, else (after the free shape) by a coarse scan from the rest pose;
    then by bisection. With a good hint that is two shapes, not even the free one. Only
    multiples of T_TOLERANCE are ever tried, so the answer depends on the inputs, not on
    the hint, as long as the shapes overlap from the contact on (a finger pressing on goes
    deeper into what it touches).
    """
    strains = np.asarray(strains, dtype=float)
    geometry = finger.geometry
    shapes: dict[int, tuple[FingerPose, np.ndarray, str | None]] = {}

    def shape(k: int) -> tuple[FingerPose, np.ndarray, str | None]:
        """Pose, polygon and first obstacle overlapped (None: clear) at share k·T."""
        if k not in shapes:
            pose = forward((k * T_TOLERANCE if k < STEPS else 1.0) * strains, geometry)
            polygon = scene.finger_polygon(finger, pose, z)
            shapes[k] = (pose, polygon, _first_overlap(polygon, obstacles))
        return shapes[k]

    free_pose = forward(strains, geometry)

    def free() -> FingerState:
        return FingerState(free_pose, free_pose, _triple(strains), shape(STEPS)[1], Contact())

    # Invariant: shape ``lo`` is clear and shape ``hi`` overlaps (lo None: not known yet).
    lo: int | None = None
    hi = STEPS
    if hint is not None and 0.0 < hint < 1.0:
        # Galloping: the free shape is only needed if the finger turns out not to touch.
        start = min(max(math.floor(hint / T_TOLERANCE + 1e-9), 0), STEPS - 1)
        step = 1
        if shape(start)[2] is None:
            lo = start
            while True:
                k = min(lo + step, STEPS)
                if shape(k)[2] is not None:
                    hi = k
                    break
                if k == STEPS:
                    return free()
                lo = k
                step *= 2
        else:
            hi = start
            while lo is None:
                k = max(hi - step, 0)
                if shape(k)[2] is None:
                    lo = k
                elif k == 0:
                    break
                else:
                    hi = k
                    step *= 2
    else:
        if shape(STEPS)[2] is None:
            return free()
        if shape(0)[2] is None:
            lo = 0
            for j in range(1, COARSE_STEPS):
                k = j * STEPS // COARSE_STEPS
                if shape(k)[2] is not None:
                    hi = k
                    break
                lo = k
    if lo is None:
        # Pushed into something at rest: it cannot bend.
        pose_0, polygon_0, hit_0 = shape(0)
        assert hit_0 is not None  # lo is None only when the shape at rest overlaps
        force, normal = _contact_force(scene, finger, free_pose, pose_0, polygon_0,
                                       obstacles[hit_0], z)
        return FingerState(pose_0, free_pose, _triple(strains), polygon_0,
                           Contact(hit_0, 0.0, force, normal))
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if shape(mid)[2] is None:
            lo = mid
        else:
            hi = mid
    pose_lo, polygon_lo, _ = shape(lo)
    obstacle = shape(hi)[2]
    assert obstacle is not None
    force, normal = _contact_force(scene, finger, free_pose, pose_lo, polygon_lo,
                                   obstacles[obstacle], z)
    return FingerState(pose_lo, free_pose, _triple(strains), polygon_lo,
                       Contact(obstacle, lo * T_TOLERANCE, force, normal))


def _contact_force(
    scene: SceneGeometry,
    finger: FingerSpec,
    free_pose: FingerPose,
    pose: FingerPose,
    polygon: np.ndarray,
    obstacle: np.ndarray,
    z: float,
) -> tuple[float, tuple[float, float]]:
    """Spring force at the contact point, and the contact normal (finger → obstacle)."""
    _, on_finger, _ = closest_points(polygon, obstacle)
    line = scene.finger_centre_line(finger, pose)
    line_free = scene.finger_centre_line(finger, free_pose, len(line))  # same arc points
    centre_px = scene.centre_line_pixels(finger, line, z)
    index = int(np.argmin(np.linalg.norm(centre_px - on_finger, axis=1)))
    normal = on_finger - centre_px[index]
    norm = float(np.hypot(*normal))
    if norm < 1e-9:
        return 0.0, (0.0, 0.0)
    normal = normal / norm
    # World X is image x; world Y is image −y.
    excess = line_free[index, :2] - line[index, :2]
    depth = float(excess[0] * normal[0] - excess[1] * normal[1])
    return finger.stiffness * max(depth, 0.0), (float(normal[0]), float(normal[1]))


@dataclass(frozen=True)
class FreeObjectState:
    center_y: float  # m
    velocity: float  # m/s, up positive
    held: bool  # moving with the fingers (static friction holds its weight)


def grip_force(contacts: list[Contact]) -> tuple[float, float]:
    """Total horizontal push from the left (towards +x) and from the right (towards −x)."""
    left = sum(c.push_x for c in contacts if c.push_x > 0.0)
    right = -sum(c.push_x for c in contacts if c.push_x < 0.0)
    return left, right


def friction_capacity(obj: ObjectSpec, contacts: list[Contact]) -> float:
    """Largest vertical friction force the fingers can give: μ · 2 · min(F_left, F_right)."""
    left, right = grip_force(contacts)
    return obj.friction * 2.0 * min(left, right)


def step_free_object(
    obj: ObjectSpec,
    state: FreeObjectState,
    contacts: list[Contact],
    arm_velocity: float,
    dt: float,
    lowest_center_y: float,
) -> FreeObjectState:
    """One step of a free object's vertical motion under gravity and finger friction."""
    capacity = friction_capacity(obj, contacts)
    weight = obj.mass * GRAVITY
    if capacity > 0.0 and capacity >= weight:
        velocity, held = arm_velocity, True
    else:
        relative = state.velocity - arm_velocity
        kinetic = capacity / obj.mass
        # Kinetic friction opposes sliding relative to the fingers (at rest: the fall).
        direction = math.copysign(1.0, relative) if relative != 0.0 else -1.0
        velocity = state.velocity + (-GRAVITY - direction * kinetic) * dt
        if capacity > 0.0 and (velocity - arm_velocity) * relative < 0.0:
            velocity = arm_velocity  # friction stops the sliding, it does not reverse it
        held = False
    center_y = state.center_y + velocity * dt
    if center_y <= lowest_center_y:
        center_y = lowest_center_y
        velocity = max(velocity, 0.0)
        if velocity == 0.0:
            held = held and arm_velocity >= 0.0
    return FreeObjectState(center_y, velocity, held)


def arm_target_step(z: float, target: float, dt: float, arm: ArmSpec) -> float:
    """Next arm height: towards ``target`` (clamped to the arm's range) at most max_speed."""
    goal = min(max(target, arm.z_min), arm.z_max)
    step = arm.max_speed * dt
    return z + min(max(goal - z, -step), step)


def blocked_motion(start: float, end: float, collides: Callable[[float], bool],
                   iterations: int = 20) -> float:
    """The value between ``start`` (free) and ``end`` nearest ``end`` that does not collide."""
    if not collides(end):
        return end
    lo, hi = start, end
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if collides(mid):
            hi = mid
        else:
            lo = mid
    return lo
