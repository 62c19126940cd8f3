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
                      bolt_size_px: tuple[float, float], finger_radius_px: float,
                      seed: int, gap_px: float = 24.0) -> list[Part]:
    """A grey part on the table and a beige cable down the backdrop, beside ``workspace``."""
    rng = np.random.default_rng([int(seed), 0x64697374])
    left_room = (8.0, workspace[0] - gap_px)
    right_room = (workspace[2] + gap_px, width - 8.0)
    rooms = [left_room, right_room]
    if rng.random() < 0.5:
        rooms.reverse()
    parts: list[Part] = []
    # The grey part: a shorter bolt standing on the table (or on the image's bottom).
    low, high = rooms[0]
    radius = min(0.5 * bolt_size_px[0] * float(rng.uniform(0.7, 0.9)), 0.5 * (high - low) - 4.0)
    floor = min(table_top if table_top is not None else height - 8.0, height - 2.0)
    tall = min(bolt_size_px[1] * float(rng.uniform(0.4, 0.6)), floor - 10.0)
    if radius >= 4.0 and tall > 2 * radius:
        x = float(rng.uniform(low + radius, high - radius))
        top = floor - tall
        outline = np.array([[x - radius, top], [x - radius, floor], [x + radius, floor],
                            [x + radius, top]])
        parts.append(Part('distractor_part', outline, MATERIALS['steel'],
                          axis=np.array([[x, top], [x, floor]]), radius=radius))
    # The cable: a beige tube hanging from the top edge, curving down the backdrop.
    low, high = rooms[1]
    radius = finger_radius_px * float(rng.uniform(0.5, 0.7))
    if high - low > 6 * radius:
        lo_x, hi_x = low + 2 * radius, high - 2 * radius
        xs = rng.uniform(lo_x, hi_x, size=4)
        bottom = (table_top if table_top is not None else height) - 3 * radius
        ys = np.array([-3 * radius, 0.3 * bottom, 0.65 * bottom, bottom * rng.uniform(0.8, 0.95)])
        axis = _bezier(np.column_stack((xs, ys)), 64)
        parts.append(Part('distractor_cable', tube_outline(axis, radius), MATERIALS['rubber'],
                          axis=axis, radius=radius))
    return parts
