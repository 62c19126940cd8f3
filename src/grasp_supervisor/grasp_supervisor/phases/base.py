"""What every phase of a run provides, so the Supervisor can delegate without asking which.

The :class:`~grasp_supervisor.supervisor.Supervisor` keeps the run's shared state (config,
health, set-points, arm height, attempt, stage, transitions) and turns it into Commands; a
:class:`PhaseLogic` object holds only what the current phase learns while it runs. A new
object is made on every transition, so a re-entered phase (a regrasp) starts clean.
"""

from __future__ import annotations

from collections.abc import Mapping
import math
from typing import TYPE_CHECKING, ClassVar

from grasp_supervisor.config import RampConfig
from grasp_supervisor.phases.command import Phase, Stage
from grasp_supervisor.phases.frame_view import FrameView
from grasp_supervisor.phases.progress import ProgressTable

if TYPE_CHECKING:
    from grasp_supervisor.supervisor import Supervisor


class PhaseLogic:
    """One phase: what it needs to see, how long it may take, what one frame does.

    The defaults describe a phase that takes no frame (idle and the ends): nothing needed, no
    timeout, no step. An active phase overrides ``step``, ``timeout_s``, ``needed_objects``
    and usually ``enter``, and gives its stages' weights in ``progress_table``.
    """

    phase: ClassVar[Phase]
    task: ClassVar[str | None] = None  # the name in ``config.tasks`` that runs this phase
    active: ClassVar[bool] = False  # takes frames, is watched for loss, fault and timeout
    commanding: ClassVar[bool] = False  # its set-points are sent (and held)
    first_stage: ClassVar[Stage] = Stage.NONE
    progress_table: ClassVar[ProgressTable] = ProgressTable({})

    def __init__(self, sup: Supervisor) -> None:
        self.sup = sup

    def enter(self, stage: Stage | None = None) -> None:
        """Start the phase, in ``first_stage`` unless told otherwise (a regrasp's release)."""
        self.sup.set_stage(self.first_stage if stage is None else stage)

    def step(self, frame: FrameView, dt: float) -> None:
        """One usable camera frame, ``dt`` seconds after the previous one."""

    def timeout_s(self) -> float:
        """How long the phase may last; it fails after that."""
        return math.inf

    def needed_objects(self) -> tuple[str, ...]:
        """Snakes the phase cannot do without: a frame lacking one is skipped, a loss fails."""
        return ()

    # ---------------------------------------------------------------- helpers for the phases

    @property
    def is_current(self) -> bool:
        """False once this phase has handed over (the step that ended it must stop)."""
        return self.sup.current is self

    def progress(self, done: float, total: float = 1.0) -> float:
        """The phase's progress when the current stage has done ``done`` of ``total``."""
        return self.progress_table.at(self.sup.stage, done, total)

    def elapsed_fraction(self, duration_s: float) -> float:
        """How much of ``duration_s`` the current stage has lasted, at most 1."""
        return min(1.0, self.sup.elapsed_in_stage() / max(duration_s, 1e-9))

    def ramp(self, pressure: float, distance: float, ramp: RampConfig,
             chambers: tuple[str, ...]) -> float:
        """One frame's increase: slower near contact, capped, never far ahead of the gauge."""
        cfg = self.sup.config
        factor = 1.0
        if ramp.slow_zone_px > 0 and distance < ramp.slow_zone_px:
            factor = ramp.slow_fraction + (1.0 - ramp.slow_fraction) * distance / ramp.slow_zone_px
        target = min(cfg.max_pressure_pa, pressure + ramp.ramp_pa_per_frame * factor)
        measured_all = self.sup.pressures
        if cfg.max_lead_pa > 0 and measured_all:
            measured = [measured_all[c] for c in chambers if c in measured_all]
            if measured:
                target = min(target, min(measured) + cfg.max_lead_pa)
        return max(pressure, target)


def fmt(values: Mapping[str, float], unit: str = 'px', digits: int = 2) -> str:
    """``finger1 0.50 px, finger2 0.75 px``: the reason strings' way of listing values."""
    return ', '.join(f'{k} {v:.{digits}f} {unit}' for k, v in values.items())
