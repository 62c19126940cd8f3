"""In which direction a finger must move to close its gap to the target (pixels, y down).

Everything else the supervisor measures on snakes (centroids, the collision distance used
when a ``/contacts`` entry is missing) is :mod:`grasp_common`'s, the very functions the
contact monitor and the simulator use.
"""

from __future__ import annotations

import numpy as np

from grasp_common.collision import closest_points, polygons_overlap
from grasp_common.polygons import centroid


def direction_towards(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unit vector along which ``a`` must move to close its gap to ``b``.

    The closest points give the gap's direction; when the snakes already touch, the
    centroid-to-centroid direction is the best guess left.
    """
    distance, on_a, on_b = closest_points(a, b)
    touching = distance <= 1e-6 or polygons_overlap(a, b)
    vector = centroid(b) - centroid(a) if touching else on_b - on_a
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 1e-9 else np.zeros(2)
