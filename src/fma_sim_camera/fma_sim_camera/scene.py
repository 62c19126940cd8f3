"""The scene's parts as image polygons (pixels, y down), for any arm height and finger pose.

Physics, rendering and ground truth all take their polygons from here, so what collides in
the physics is exactly what the camera shows.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from fma_sim_camera.finger_outline import centre_line_world, silhouette
from fma_sim_camera.kinematics import FingerPose, arc
from fma_sim_camera.projection import Projection
from fma_sim_camera.scenario import FingerSpec, ObjectSpec, Scenario
from grasp_common.collision import polygons_overlap

#: Centre-line samples per pixel of finger length (the silhouette's scallops stay < 0.05 px).
_SAMPLES_PER_PX = 0.5


def rectangle(center: tuple[float, float], size: tuple[float, float],
              chamfer: float = 0.0) -> np.ndarray:
    """An axis-aligned rectangle in pixels, top corners optionally chamfered, our winding."""
    cx, cy = center
    hw, hh = 0.5 * size[0], 0.5 * size[1]
    c = min(max(chamfer, 0.0), hw, hh)
    top, bottom, left, right = cy - hh, cy + hh, cx - hw, cx + hw
    if c > 0.0:
        # Screen counter-clockwise: down the left side, along the bottom, up the right side.
        points = [(left, top + c), (left, bottom), (right, bottom), (right, top + c),
                  (right - c, top), (left + c, top)]
    else:
        points = [(left, top), (left, bottom), (right, bottom), (right, top)]
    return np.array(points, dtype=float)



@functools.lru_cache(maxsize=64)
def _unit_samples(samples: int) -> np.ndarray:
    """``np.linspace(0, 1, samples)``, read-only, made once."""
    u = np.linspace(0.0, 1.0, samples)
    u.flags.writeable = False
    return u


class SceneGeometry:
    """Polygons of the palm, arm, table, fingers and objects of one scenario."""

    def __init__(self, scenario: Scenario, projection: Projection) -> None:
        self.scenario = scenario
        self.projection = projection

    # ---------------------------------------------------------------- gripper
    def palm_polygon(self, z: float) -> np.ndarray:
        arm = self.scenario.arm
        w, h = arm.palm_size
        center = self.projection.to_pixels(arm.x, arm.palm_bottom + z + 0.5 * h)
        s = self.projection.pixels_per_metre
        return rectangle((center[0], center[1]), (w * s, h * s))

    def arm_polygon(self, z: float) -> np.ndarray:
        """The arm: a bar from the palm's top to above the image."""
        arm = self.scenario.arm
        s = self.projection.pixels_per_metre
        x, top_of_palm = self.projection.to_pixels(arm.x, arm.palm_bottom + z + arm.palm_size[1])
        half = 0.5 * arm.arm_width * s
        return np.array([(x - half, -10.0), (x - half, top_of_palm), (x + half, top_of_palm),
                         (x + half, -10.0)])

    def finger_base(self, finger: FingerSpec, z: float) -> np.ndarray:
        """Pixel position of the finger's base (centre of its root, on the palm's bottom)."""
        # projection.to_pixels, the same arithmetic on floats (it is called for every shape).
        cx, cy = self.projection.center
        scale = self.projection.pixels_per_metre
        return np.array((cx + scale * float(finger.base_x),
                         cy - scale * float(self.scenario.arm.palm_bottom + z)))

    def finger_centre_line(self, finger: FingerSpec, pose: FingerPose,
                           samples: int | None = None) -> np.ndarray:
        """Centre line in world metres relative to the base (X, Y up, depth), base to tip.

        ``samples`` points evenly spaced along the arc (default: two pixels apart).
        """
        if samples is None:
            length_px = self.projection.pixels(max(pose.length, finger.length))
            samples = max(16, math.ceil(length_px * _SAMPLES_PER_PX) + 1)
        return centre_line_world(pose, finger.mount_angle, samples)

    def finger_polygon(self, finger: FingerSpec, pose: FingerPose, z: float) -> np.ndarray:
        """The finger's silhouette in the image."""
        return silhouette(self.finger_centre_pixels(finger, pose, z),
                          finger.radius * self.projection.pixels_per_metre)

    def finger_centre_pixels(self, finger: FingerSpec, pose: FingerPose, z: float) -> np.ndarray:
        """``centre_line_pixels(finger, finger_centre_line(finger, pose), z)``, faster.

        The same arithmetic in the same order (so the same numbers to the last bit) without
        the intermediate arrays: the contact search calls this a few times a finger a frame.
        """
        length_px = self.projection.pixels(max(pose.length, finger.length))
        u = _unit_samples(max(16, math.ceil(length_px * _SAMPLES_PER_PX) + 1))
        radial, axial = arc(pose, u)
        c, s = math.cos(finger.mount_angle), math.sin(finger.mount_angle)
        x = c * (radial * math.cos(pose.phi)) - s * (radial * math.sin(pose.phi))
        base = self.finger_base(finger, z)
        scale = self.projection.pixels_per_metre
        centre = np.empty((len(u), 2))
        centre[:, 0] = base[0] + scale * x
        centre[:, 1] = base[1] - scale * -axial
        return centre

    def centre_line_pixels(self, finger: FingerSpec, line: np.ndarray, z: float) -> np.ndarray:
        """A centre line from :meth:`finger_centre_line` in image pixels."""
        base = self.finger_base(finger, z)
        s = self.projection.pixels_per_metre
        return np.column_stack((base[0] + s * line[:, 0], base[1] - s * line[:, 1]))

    # ---------------------------------------------------------------- objects
    def object_polygon(self, obj: ObjectSpec, center_y: float | None = None) -> np.ndarray:
        """The object's outline with its centre at height ``center_y`` (m; default: start)."""
        y = obj.center[1] if center_y is None else center_y
        s = self.projection.pixels_per_metre
        center = self.projection.to_pixels(obj.center[0], y)
        return rectangle((center[0], center[1]), (obj.size[0] * s, obj.size[1] * s),
                         obj.chamfer * s)

    def table_polygon(self) -> np.ndarray | None:
        table = self.scenario.table
        if table is None:
            return None
        _, top = self.projection.to_pixels(0.0, table.top)
        w, h = self.projection.width, self.projection.height
        return np.array([(-10.0, top), (-10.0, h + 10.0), (w + 10.0, h + 10.0), (w + 10.0, top)])

    # ---------------------------------------------------------------- checks
    def rest_problems(self) -> str | None:
        """Why the scene cannot start as written (overlaps, parts outside the image), or None."""
        rest = {f.name: self.finger_polygon(f, FingerPose(0.0, 0.0, f.length), 0.0)
                for f in self.scenario.fingers}
        objects = {o.name: self.object_polygon(o) for o in self.scenario.objects}
        width, height = self.projection.width, self.projection.height
        palm = self.palm_polygon(0.0)
        table = self.table_polygon()
        arm = self.scenario.arm
        for finger in self.scenario.fingers:
            if abs(finger.base_x - arm.x) + finger.radius > 0.5 * arm.palm_size[0] + 1e-9:
                return f'{finger.name} is not under the palm (base_x {finger.base_x} m)'
        for name, polygon in {**rest, **objects}.items():
            if (polygon[:, 0].min() < 0.0 or polygon[:, 1].min() < 0.0
                    or polygon[:, 0].max() > width - 1 or polygon[:, 1].max() > height - 1):
                return f'{name} is not entirely inside the {width}×{height} image'
        finger_names = list(rest)
        for i, name in enumerate(finger_names):
            for other in finger_names[i + 1:]:
                if polygons_overlap(rest[name], rest[other]):
                    return f'{name} and {other} touch at rest: move their bases apart'
        for name, polygon in rest.items():
            for other, shape in objects.items():
                if polygons_overlap(polygon, shape):
                    return f'{name} at rest overlaps {other}: move them apart'
            if table is not None and polygons_overlap(polygon, table):
                return f'{name} at rest reaches into the table'
        names = list(objects)
        for i, name in enumerate(names):
            if polygons_overlap(objects[name], palm):
                return f'{name} overlaps the palm'
            for other in names[i + 1:]:
                if polygons_overlap(objects[name], objects[other]):
                    return f'{name} overlaps {other}'
            fixed = self.scenario.object(name).kind == 'fixed'
            if fixed and table is not None and polygons_overlap(objects[name], table):
                return f'{name} (fixed) reaches into the table'
        return None
