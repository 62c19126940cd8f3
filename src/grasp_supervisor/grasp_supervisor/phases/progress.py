"""How much of a phase's 0..1 progress each of its stages is worth, as data.

Each phase class holds one :class:`ProgressTable`; a stage reports only how far it has got
itself, and the table places that within the phase. Reweighting a phase is then an edit of
its table, not of the arithmetic in its step.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from grasp_supervisor.phases.command import Stage


@dataclass(frozen=True)
class ProgressTable:
    """``stage -> (start, span)``: the stage covers ``start .. start + span`` of its phase."""

    weights: Mapping[Stage, tuple[float, float]]

    def __post_init__(self) -> None:
        for stage, (start, span) in self.weights.items():
            if start < 0.0 or span < 0.0 or start + span > 1.0 + 1e-12:
                raise ValueError(f'stage {stage.value!r}: ({start}, {span}) is not within 0..1')

    def at(self, stage: Stage, done: float, total: float = 1.0) -> float:
        """The phase's progress when ``stage`` has done ``done`` of ``total`` of its work.

        ``start + span * done / total``, in that order: the lift's ``0.95 * z / lift`` is
        then the same float as ever, not ``0.95 * (z / lift)``. ``done`` is not clipped
        (the Command clips), so a gap that grows shows as negative progress in the status.
        """
        start, span = self.weights[stage]
        return start + span * done / total
