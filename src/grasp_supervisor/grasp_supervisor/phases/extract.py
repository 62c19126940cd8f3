"""Extract (section VI): lift the arm and check by vision, every frame, that the target follows.

The target's centroid displacement is compared with the fingers' mean displacement: a
difference above ``extract.slip_tolerance_px`` (it lags, or moves the other way) or a finger
gap above ``extract.contact_open_px`` is a slip, and the grasp is retried.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasp_supervisor.phases.base import PhaseLogic, fmt
from grasp_supervisor.phases.command import Phase, Stage
from grasp_supervisor.phases.frame_view import FrameView
from grasp_supervisor.phases.progress import ProgressTable


@dataclass(frozen=True)
class _Motion:
    """Image displacement since the phase's first frame."""

    fingers: np.ndarray  # the fingers' mean
    target: np.ndarray
    lag: float  # |fingers - target|


class ExtractPhase(PhaseLogic):
    """Lift to ``lift_height_m``, hold ``hold_s``, then require the fingers to have risen."""

    phase = Phase.EXTRACT
    task = 'extract'
    active = True
    commanding = True
    first_stage = Stage.LIFT
    # The lift is measured by the arm height; the hold at the top is the last few percent.
    progress_table = ProgressTable({Stage.LIFT: (0.0, 0.95), Stage.HOLD: (0.95, 0.05)})

    def enter(self, stage: Stage | None = None) -> None:
        self.fingers_start: np.ndarray | None = None
        self.target_start: np.ndarray | None = None
        self.sup.z_active = True
        super().enter(stage)

    def timeout_s(self) -> float:
        return self.sup.config.extract.timeout_s

    def needed_objects(self) -> tuple[str, ...]:
        cfg = self.sup.config.grasp
        return (*cfg.fingers, cfg.target)

    def step(self, frame: FrameView, dt: float) -> None:
        sup = self.sup
        cfg = sup.config
        fingers, target = cfg.grasp.fingers, cfg.grasp.target
        fingers_now = np.mean([frame.centroid(f) for f in fingers], axis=0)
        target_now = frame.centroid(target)
        if self.fingers_start is None or self.target_start is None:
            self.fingers_start, self.target_start = fingers_now, target_now
        fingers_moved = fingers_now - self.fingers_start
        target_moved = target_now - self.target_start
        motion = _Motion(fingers_moved, target_moved,
                         float(np.linalg.norm(fingers_moved - target_moved)))
        distances = {f: frame.distance(f, target) for f in fingers}
        for f, d in distances.items():
            sup.note_distance(f, target, d)
        opened = {f: d for f, d in distances.items() if d > cfg.extract.contact_open_px}
        if motion.lag > cfg.extract.slip_tolerance_px:
            against = float(fingers_moved @ target_moved) < 0
            how = 'moved against' if against else 'lagged'
            sup.retry(f'slip: {target} {how} the fingers by {motion.lag:.1f} px '
                      f'(> {cfg.extract.slip_tolerance_px} px) at z = {sup.z_m:.4f} m')
            return
        if opened:
            sup.retry(f'slip: contact opened during extraction ({fmt(opened)} > '
                      f'{cfg.extract.contact_open_px} px) at z = {sup.z_m:.4f} m')
            return
        stages = {Stage.LIFT: self._lift, Stage.HOLD: self._hold}
        stages[sup.stage](motion, dt)

    # ---------------------------------------------------------------- stages

    def _lift(self, motion: _Motion, dt: float) -> None:
        sup = self.sup
        cfg = sup.config.extract
        lift = cfg.lift_height_m
        sup.z_m = min(lift, sup.z_m + cfg.lift_rate_m_s * dt)
        sup.progress = self.progress(sup.z_m, lift)
        if sup.z_m >= lift:
            sup.set_stage(Stage.HOLD)

    def _hold(self, motion: _Motion, dt: float) -> None:
        """At the top for ``hold_s``; an arm that never moved shows as fingers that did not."""
        sup = self.sup
        cfg = sup.config
        sup.progress = self.progress(self.elapsed_fraction(cfg.extract.hold_s))
        if sup.elapsed_in_stage() < cfg.extract.hold_s:
            return
        target = cfg.grasp.target
        rise = float(np.linalg.norm(motion.fingers))
        if rise < cfg.extract.min_rise_px:
            sup.end(Phase.FAILED, f'extract: the fingers moved only {rise:.1f} px in the '
                                  f'image (< {cfg.extract.min_rise_px} px) while z rose to '
                                  f'{sup.z_m:.4f} m: is the arm moving?')
            return
        sup.advance(f'extracted: {target} moved {np.linalg.norm(motion.target):.1f} px with '
                    f'the fingers ({rise:.1f} px), lag {motion.lag:.1f} px, z = {sup.z_m:.4f} m')
