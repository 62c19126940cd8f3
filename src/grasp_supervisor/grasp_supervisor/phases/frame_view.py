"""One observation's geometry as the phases ask for it: polygons, centroids, distances."""

from __future__ import annotations

import numpy as np

from grasp_common.collision import outline_distance
from grasp_common.contact_pairs import pair_key
from grasp_common.polygons import centroid
from grasp_supervisor.observation import Observation


class FrameView:
    """Distances from ``/contacts`` or, if a frame lacks them, from the polygons.

    Centroids are cached: a phase asks for the same finger's several times in one frame.
    """

    def __init__(self, obs: Observation) -> None:
        self.obs = obs
        self._centroids: dict[str, np.ndarray] = {}

    def polygon(self, name: str) -> np.ndarray:
        return self.obs.snakes[name]

    def centroid(self, name: str) -> np.ndarray:
        if name not in self._centroids:
            self._centroids[name] = centroid(self.obs.snakes[name])
        return self._centroids[name]

    def distance(self, a: str, b: str) -> float:
        contact = self.obs.contacts.get(pair_key(a, b))
        if contact is not None and np.isfinite(contact.distance_px):
            return max(0.0, float(contact.distance_px))
        return outline_distance(self.obs.snakes[a], self.obs.snakes[b])
