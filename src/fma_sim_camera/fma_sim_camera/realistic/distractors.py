"""Background objects that look like the tracked ones and never come near the gripper.

A real bench is cluttered: a second grey part lies on the table, a beige cable hangs down
the backdrop. Each is placed, from the seed, beside the workspace (everything the gripper,
its fingers and the objects can reach), at least ``gap_px`` from it, so it never touches a
tracked part; it may well sit in a tracker's search region, which is the point.
"""

from __future__ import annotations

import numpy as np

from fma_sim_camera.realistic.materials import MATERIALS
from fma_sim_camera.realistic.renderer import Part

Box = tuple[float, float, float, float]  # x0, y0, x1, y1 pixels


def tube_outline(axis: np.ndarray, radius: float, samples_per_px: float = 0.5) -> np.ndarray:
    """The outline of a tube of ``radius`` round the polyline ``axis``, with round ends."""
    axis = np.asarray(axis, dtype=float)
    tangents = np.gradient(axis, axis=0)
    tangents /= np.maximum(np.linalg.norm(tangents, axis=1), 1e-12)[:, None]
    normals = np.column_stack((-tangents[:, 1], tangents[:, 0]))
    left = axis + radius * normals
    right = axis - radius * normals
    steps = max(int(np.pi * radius * samples_per_px), 6)

    def cap(centre: np.ndarray, start: np.ndarray) -> np.ndarray:
        angle0 = np.arctan2(start[1], start[0])
        angles = angle0 - np.linspace(0.0, np.pi, steps + 2)[1:-1]
        return centre + radius * np.column_stack((np.cos(angles), np.sin(angles)))

    end_cap = cap(axis[-1], normals[-1])
    start_cap = cap(axis[0], -normals[0])
    return np.concatenate((left, end_cap, right[::-1], start_cap))


def _bezier(points: np.ndarray, count: int) -> np.ndarray:
    t = np.linspace(0.0, 1.0, count)[:, None]
    p0, p1, p2, p3 = points
    return ((1 - t) ** 3) * p0 + 3 * ((1 - t) ** 2) * t * p1 + 3 * (1 - t) * t * t * p2 \
        + t ** 3 * p3


def place_distractors(width: int, height: int, workspace: Box, table_top: float | None,
                      pixels_per_metre: float, finger_radius_px: float, seed: int,
                      gap_px: float = 24.0) -> list[Part]:
    """A grey part on the table and a beige cable down the backdrop, beside ``workspace``.

    Each goes to a side of the workspace with room for it (the two to different sides when
    both have room); a side too narrow for either gets neither.
    """
    rng = np.random.default_rng([int(seed), 0x64697374])
    rooms = [(8.0, workspace[0] - gap_px), (workspace[2] + gap_px, width - 8.0)]
    if rng.random() < 0.5:
        rooms.reverse()
    floor = min(table_top if table_top is not None else height - 8.0, height - 2.0)
    parts: list[Part] = []
    # The grey part: a short steel bolt standing on the table (or on the image's bottom).
    radius = 0.005 * pixels_per_metre * float(rng.uniform(0.8, 1.1))
    tall = min(0.02 * pixels_per_metre * float(rng.uniform(0.8, 1.2)), 0.5 * floor)
    part_room = next((room for room in rooms if room[1] - room[0] >= 2 * radius + 4), None)
    part_top = floor
    if part_room is not None:
        low, high = part_room
        x = float(rng.uniform(low + radius, high - radius))
        part_top = floor - tall
        outline = np.array([[x - radius, part_top], [x - radius, floor], [x + radius, floor],
                            [x + radius, part_top]])
        parts.append(Part('distractor_part', outline, MATERIALS['steel'],
                          axis=np.array([[x, part_top], [x, floor]]), radius=radius))
    # The cable: a beige tube hanging from the top edge, curving down the backdrop.
    radius = finger_radius_px * float(rng.uniform(0.5, 0.7))
    others = [room for room in rooms if room is not part_room] + [part_room]
    cable_room = next((room for room in others
                       if room is not None and room[1] - room[0] > 6 * radius), None)
    if cable_room is not None:
        low, high = cable_room
        xs = rng.uniform(low + 2 * radius, high - 2 * radius, size=4)
        bottom = floor - 3 * radius
        if cable_room is part_room:  # above the part, not through it
            bottom = part_top - 3 * radius - 10.0
        ys = np.array([-3 * radius, 0.3 * bottom, 0.65 * bottom,
                       bottom * float(rng.uniform(0.8, 0.95))])
        axis = _bezier(np.column_stack((xs, ys)), 64)
        parts.append(Part('distractor_cable', tube_outline(axis, radius), MATERIALS['rubber'],
                          axis=axis, radius=radius))
    return parts
