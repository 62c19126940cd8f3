"""The supervisor's phases and what one step of the phase logic asks the node to do."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np


class Phase(StrEnum):
    """Values of ``/supervisor/phase``."""

    IDLE = 'idle'
    CALIBRATE = 'calibrate'
    TOUCH = 'touch'
    GRASP = 'grasp'
    EXTRACT = 'extract'
    DONE = 'done'
    FAILED = 'failed'
    ABORTED = 'aborted'


ACTIVE_PHASES = frozenset({Phase.CALIBRATE, Phase.TOUCH, Phase.GRASP, Phase.EXTRACT})
PHASE_OF_TASK = {
    'calibrate': Phase.CALIBRATE,
    'touch': Phase.TOUCH,
    'grasp': Phase.GRASP,
    'extract': Phase.EXTRACT,
}


@dataclass(frozen=True)
class Transition:
    phase: Phase
    reason: str


@dataclass(frozen=True)
class Command:
    """The result of one step: what to publish, stamped with the frame that caused it.

    ``setpoints`` (Pa, in chamber wire order) and ``z_m`` are ``None`` when nothing is to be
    commanded; ``vent`` asks for the driver's vent service as well; ``transitions`` lists the
    phase changes of this step in order (usually none).
    """

    stamp_ns: int
    phase: Phase
    stage: str
    progress: float
    attempt: int
    reason: str
    setpoints: np.ndarray | None
    z_m: float | None
    vent: bool
    transitions: tuple[Transition, ...]
