"""What the supervisor sees of one camera frame, as plain data (no ROS types).

The node assembles one :class:`Observation` per frame from ``/snakes/<object>``,
``/contacts``, ``/snakes/status``, ``/fma/state`` and ``/diagnostics``; the phase logic
never sees a message. Time is explicit: ``now`` is the supervisor's clock (for rates and
timeouts), ``stamp_ns`` is the image's stamp, carried into every command it causes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from grasp_common.contact_pairs import pair_key, split_pair

# diagnostic_msgs/DiagnosticStatus levels
OK, WARN, ERROR, STALE = 0, 1, 2, 3


@dataclass(frozen=True)
class Health:
    """The tracker's verdict on one snake: OK tracking, WARN degraded, ERROR lost."""

    level: int
    message: str = ''


@dataclass(frozen=True)
class Contact:
    """One ``/contacts`` entry: gap in px (0 when touching) and its rate (negative closing)."""

    distance_px: float
    rate_px_s: float = 0.0


def parse_pair(name: str) -> frozenset[str] | None:
    """``"finger1|bolt"`` -> key, or ``None`` if the name is not a pair."""
    parts = split_pair(name)
    return None if parts is None else pair_key(*parts)


@dataclass(frozen=True)
class Observation:
    """One frame: snakes (polygons, (N, 2) px), contacts, health and measured pressures."""

    now: float
    stamp_ns: int
    snakes: Mapping[str, np.ndarray] = field(default_factory=dict)
    contacts: Mapping[frozenset[str], Contact] = field(default_factory=dict)
    statuses: Mapping[str, Health] = field(default_factory=dict)
    pressures: Mapping[str, float] | None = None
    driver_fault: str | None = None
