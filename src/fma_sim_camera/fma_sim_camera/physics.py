"""Contact, friction and the arm: what keeps the simulated fingers out of the objects.

* A finger never passes through an obstacle (an object, the table, another finger). Its
  shape is the constant-curvature pose of the strains t·ε, where ε are the strains its
  pressures ask for and t ∈ [0, 1] the share it actually reaches: the largest multiple of
  10⁻⁴ whose silhouette overlaps nothing (first overlap found on a coarse scan or around a
  hint, then bisection), so the outlines end up about 0.02 px apart.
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

from fma_sim_camera.geometry import closest_points, polygons_overlap
from fma_sim_camera.kinematics import FingerPose, forward
from fma_sim_camera.scenario import GRAVITY, ArmSpec, FingerSpec, ObjectSpec
from fma_sim_camera.scene import SceneGeometry

COARSE_STEPS = 8
#: The search stops when the share t at contact is known to this: about 0.02 px at the tip.
T_TOLERANCE = 1e-4
#: A hint is tried as the bracket [hint − HINT_BELOW, hint + HINT_ABOVE].
HINT_BELOW = 1e-5
HINT_ABOVE = 2.0 * T_TOLERANCE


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

    ``hint`` is a guess of the share t at contact (from the previous frame); when it
    brackets the contact, two evaluations replace the full search.
    """
    strains = np.asarray(strains, dtype=float)
    geometry = finger.geometry

    def shape(t: float) -> tuple[FingerPose, np.ndarray]:
        pose = forward(t * strains, geometry)
        return pose, scene.finger_polygon(finger, pose, z)

    free_pose, free_polygon = shape(1.0)
    hit = _first_overlap(free_polygon, obstacles)
    if hit is None:
        return FingerState(free_pose, free_pose, _triple(strains), free_polygon, Contact())

    # Invariant: the shape at ``lo`` is clear, the one at ``hi`` overlaps ``hit``.
    lo, hi = 0.0, 1.0
    pose_lo, polygon_lo = None, None
    if hint is not None and HINT_BELOW < hint < 1.0 - HINT_ABOVE:
        # Pressing on as before, the contact is where it was: try a tight bracket first.
        pose_a, polygon_a = shape(hint - HINT_BELOW)
        if _first_overlap(polygon_a, obstacles) is None:
            found = _first_overlap(shape(hint + HINT_ABOVE)[1], obstacles)
            if found is not None:
                lo, pose_lo, polygon_lo = hint - HINT_BELOW, pose_a, polygon_a
                hi, hit = hint + HINT_ABOVE, found
    if pose_lo is None:
        pose_lo, polygon_lo = shape(0.0)
        at_rest = _first_overlap(polygon_lo, obstacles)
        if at_rest is not None:
            hit, hi = at_rest, 0.0  # pushed into something at rest: it cannot bend
        else:
            for k in range(1, COARSE_STEPS):
                t = k / COARSE_STEPS
                pose_t, polygon_t = shape(t)
                found = _first_overlap(polygon_t, obstacles)
                if found is not None:
                    hi, hit = t, found
                    break
                lo, pose_lo, polygon_lo = t, pose_t, polygon_t
    while hi - lo > T_TOLERANCE:
        mid = 0.5 * (lo + hi)
        pose_mid, polygon_mid = shape(mid)
        found = _first_overlap(polygon_mid, obstacles)
        if found is None:
            lo, pose_lo, polygon_lo = mid, pose_mid, polygon_mid
        else:
            hi, hit = mid, found
    if hi > lo:
        # Snap to the largest clear multiple of T_TOLERANCE, so that the answer depends on
        # the inputs only, not on the path of the search (a hint or not): unchanged inputs
        # give the identical polygon, which the world's cache relies on.
        k = math.floor(lo / T_TOLERANCE + 1e-9)
        if (k + 1) * T_TOLERANCE < hi:
            pose_k, polygon_k = shape((k + 1) * T_TOLERANCE)
            found = _first_overlap(polygon_k, obstacles)
            if found is None:
                k += 1
                lo, pose_lo, polygon_lo = k * T_TOLERANCE, pose_k, polygon_k
            else:
                hit = found
        if k * T_TOLERANCE != lo:
            pose_k, polygon_k = shape(k * T_TOLERANCE)
            if _first_overlap(polygon_k, obstacles) is None:
                lo, pose_lo, polygon_lo = k * T_TOLERANCE, pose_k, polygon_k
    obstacle = hit
    force, normal = _contact_force(scene, finger, free_pose, pose_lo, polygon_lo,
                                   obstacles[obstacle], z)
    return FingerState(pose_lo, free_pose, _triple(strains), polygon_lo,
                       Contact(obstacle, lo, force, normal))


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
    on_finger, _ = closest_points(polygon, obstacle)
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
