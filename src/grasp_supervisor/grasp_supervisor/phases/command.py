"""The names the supervisor publishes and what one step of the phase logic asks the node to do.

``Phase`` and ``Stage`` are StrEnums: their values are the strings on ``/supervisor/phase``
and ``/supervisor/status``, so they compare equal to (and format as) those strings.
"""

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


class Stage(StrEnum):
    """Values of the ``stage`` key of ``/supervisor/status``: where a phase is within itself.

    One list for every phase: a name such as ``settle`` means the same kind of wait wherever
    it is used (after a calibration pulse, after the grasp's squeeze).
    """

    NONE = ''  # between phases, and in the phases that take no frame
    BASELINE = 'baseline'  # calibrate: remember where the fingers rest
    PULSE = 'pulse'  # calibrate: one chamber of each finger inflated
    SETTLE = 'settle'  # calibrate: vented after a pulse; grasp: squeezed, waiting
    APPROACH = 'approach'  # touch: ramping until contact
    RELEASE = 'release'  # grasp: vented and lowering before a regrasp
    CLOSE = 'close'  # grasp: ramping both fingers until both touch
    STABILITY = 'stability'  # grasp: one finger pushes, the other yields
    LIFT = 'lift'  # extract: the arm rises
    HOLD = 'hold'  # extract: at the top, still watching for slip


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
    stage: Stage
    progress: float
    attempt: int
    reason: str
    setpoints: np.ndarray | None
    z_m: float | None
    vent: bool
    transitions: tuple[Transition, ...]
