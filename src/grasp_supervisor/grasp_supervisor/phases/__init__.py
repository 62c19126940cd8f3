"""The supervisor's phases: one class per phase, and the registry the Supervisor delegates to.

To add a phase: give it a :class:`Phase` value (its name on ``/supervisor/phase``), write one
:class:`PhaseLogic` subclass (``enter``, ``step``, ``timeout_s``, ``needed_objects``, its
stages in :class:`Stage` and their weights in a :class:`ProgressTable`) and list it in
``PHASES``. A phase run as a task names it in ``task``; the configuration's task list
(``config.TASKS``) must then accept that name.
"""

from __future__ import annotations

from grasp_supervisor.phases.base import PhaseLogic
from grasp_supervisor.phases.calibrate import CalibratePhase
from grasp_supervisor.phases.command import Command, Phase, Stage, Transition
from grasp_supervisor.phases.extract import ExtractPhase
from grasp_supervisor.phases.frame_view import FrameView
from grasp_supervisor.phases.grasp import GraspPhase
from grasp_supervisor.phases.passive import AbortedPhase, DonePhase, FailedPhase, IdlePhase
from grasp_supervisor.phases.progress import ProgressTable
from grasp_supervisor.phases.touch import TouchPhase

PHASES: dict[Phase, type[PhaseLogic]] = {
    cls.phase: cls
    for cls in (IdlePhase, CalibratePhase, TouchPhase, GraspPhase, ExtractPhase, DonePhase,
                FailedPhase, AbortedPhase)
}
ACTIVE_PHASES = frozenset(p for p, cls in PHASES.items() if cls.active)
PHASE_OF_TASK = {cls.task: p for p, cls in PHASES.items() if cls.task is not None}

__all__ = [
    'ACTIVE_PHASES',
    'PHASES',
    'PHASE_OF_TASK',
    'AbortedPhase',
    'CalibratePhase',
    'Command',
    'DonePhase',
    'ExtractPhase',
    'FailedPhase',
    'FrameView',
    'GraspPhase',
    'IdlePhase',
    'Phase',
    'PhaseLogic',
    'ProgressTable',
    'Stage',
    'TouchPhase',
    'Transition',
]
