"""The phases that take no frame: idle before a run, and the three ways a run ends.

Nothing is needed and nothing times out; only ``done`` keeps commanding, to hold what the
last task reached (the touch's pressure, the lifted grasp). ``failed`` and ``aborted`` are
entered with zero set-points and a vent request (:meth:`Supervisor.end`).
"""

from __future__ import annotations

from grasp_supervisor.phases.base import PhaseLogic
from grasp_supervisor.phases.command import Phase


class IdlePhase(PhaseLogic):
    """Waiting for ``start``: nothing is commanded."""

    phase = Phase.IDLE


class DonePhase(PhaseLogic):
    """Every task succeeded: hold the set-points and the arm height."""

    phase = Phase.DONE
    commanding = True


class FailedPhase(PhaseLogic):
    """Loss, fault, timeout, stalled camera, slip after the last attempt: vented."""

    phase = Phase.FAILED


class AbortedPhase(PhaseLogic):
    """Stopped on request: vented."""

    phase = Phase.ABORTED
