"""Grasp (section VI): close two fingers on the target, squeeze a margin more, let it settle.

With ``grasp.stability_check`` (section III) one finger then pushes harder and the other
yields: the target must move as the fingers do. A regrasp enters this phase at ``release``:
vented, the arm lowered back to the start, before closing again.
"""

from __future__ import annotations

import numpy as np

from grasp_supervisor.phases.base import PhaseLogic, fmt
from grasp_supervisor.phases.command import Phase, Stage
from grasp_supervisor.phases.frame_view import FrameView
from grasp_supervisor.phases.progress import ProgressTable


class GraspPhase(PhaseLogic):
    """Release (a regrasp only), close, settle, optionally the stability check; then hand over."""

    phase = Phase.GRASP
    task = 'grasp'
    active = True
    commanding = True
    first_stage = Stage.CLOSE
    # Closing the gaps is most of the work; settling and the perturbation share the rest.
    progress_table = ProgressTable({
        Stage.RELEASE: (0.0, 0.0),
        Stage.CLOSE: (0.0, 0.8),
        Stage.SETTLE: (0.8, 0.1),
        Stage.STABILITY: (0.9, 0.1),
    })

    def enter(self, stage: Stage | None = None) -> None:
        fingers = self.sup.config.grasp.fingers
        self.pressure: dict[str, float] = {f: 0.0 for f in fingers}
        self.start_distance: dict[str, float] = {}  # per finger, from its first distance
        self.contact_pressure: dict[str, float] = {}  # when both fingers first touched
        self.held_pressure: dict[str, float] = {}  # before the perturbation
        self.baseline: dict[str, np.ndarray] = {}  # centroids before the perturbation
        super().enter(stage)

    def timeout_s(self) -> float:
        return self.sup.config.grasp.timeout_s

    def needed_objects(self) -> tuple[str, ...]:
        cfg = self.sup.config.grasp
        return (*cfg.fingers, cfg.target)

    def step(self, frame: FrameView, dt: float) -> None:
        cfg = self.sup.config.grasp
        distances = {f: frame.distance(f, cfg.target) for f in cfg.fingers}
        for f, d in distances.items():
            self.sup.note_distance(f, cfg.target, d)
        stages = {Stage.RELEASE: self._release, Stage.CLOSE: self._close,
                  Stage.SETTLE: self._settle, Stage.STABILITY: self._stability}
        stages[self.sup.stage](frame, distances, dt)

    def _chambers(self, finger: str) -> tuple[str, ...]:
        return self.sup.choices[('grasp', finger)].chambers

    # ---------------------------------------------------------------- stages

    def _release(self, frame: FrameView, distances: dict[str, float], dt: float) -> None:
        """Vented: lower the arm back to the start and let the fingers open."""
        sup = self.sup
        cfg = sup.config
        sup.clear_setpoints()
        if sup.z_active:
            sup.z_m = max(0.0, sup.z_m - cfg.extract.lower_rate_m_s * dt)
        sup.progress = self.progress(self.elapsed_fraction(cfg.grasp.release_s))
        lowered = not sup.z_active or sup.z_m <= 0.0
        if lowered and sup.elapsed_in_stage() >= cfg.grasp.release_s:
            sup.set_stage(Stage.CLOSE)

    def _close(self, frame: FrameView, distances: dict[str, float], dt: float) -> None:
        """Ramp each finger still apart; once both touch, squeeze the attempt's margin."""
        sup = self.sup
        cfg = sup.config
        threshold = cfg.contact_threshold_px
        for f, d in distances.items():
            self.start_distance.setdefault(f, max(d, threshold))
        remaining = max(d / self.start_distance[f] for f, d in distances.items())
        sup.progress = self.progress(1.0 - min(1.0, remaining))
        if all(d < threshold for d in distances.values()):
            margin = cfg.grasp.margin_for(sup.attempt)
            self.contact_pressure = dict(self.pressure)
            for f in distances:
                squeezed = self.pressure[f] * (1.0 + margin) + cfg.grasp.margin_pa
                self.pressure[f] = min(cfg.max_pressure_pa, squeezed)
                sup.set_pressure(self._chambers(f), self.pressure[f])
            sup.reason = (f'grasp: both fingers touch {cfg.grasp.target} ({fmt(distances)}) '
                          f'at {fmt(self.contact_pressure, "Pa", 0)}; squeezing '
                          f'+{margin:.0%} + {cfg.grasp.margin_pa:.0f} Pa')
            sup.set_stage(Stage.SETTLE)
            return
        for f, d in distances.items():
            if d >= threshold:
                chambers = self._chambers(f)
                self.pressure[f] = self.ramp(self.pressure[f], d, cfg.grasp.ramp, chambers)
                sup.set_pressure(chambers, self.pressure[f])

    def _settle(self, frame: FrameView, distances: dict[str, float], dt: float) -> None:
        """Squeezed: after ``settle_s`` both contacts must still be closed."""
        sup = self.sup
        cfg = sup.config
        sup.progress = self.progress(self.elapsed_fraction(cfg.grasp.settle_s))
        if sup.elapsed_in_stage() < cfg.grasp.settle_s:
            return
        opened = {f: d for f, d in distances.items() if d > cfg.extract.contact_open_px}
        if opened:
            sup.reason = f'grasp: contact opened while squeezing ({fmt(opened)}); closing again'
            sup.set_stage(Stage.CLOSE)
        elif cfg.grasp.stability_check:
            self._start_stability(frame)
        else:
            sup.advance(f'grasped {cfg.grasp.target}: {fmt(distances)}; set-points '
                        f'{fmt(self.pressure, "Pa", 0)}')

    def _stability(self, frame: FrameView, distances: dict[str, float], dt: float) -> None:
        sup = self.sup
        sup.progress = self.progress(self.elapsed_fraction(sup.config.grasp.stability_s))
        if sup.elapsed_in_stage() >= sup.config.grasp.stability_s:
            self._finish_stability(frame, distances)

    # ---------------------------------------------------------------- the stability check

    def _start_stability(self, frame: FrameView) -> None:
        """Section III: push with one finger, yield with the other; the target must follow."""
        sup = self.sup
        cfg = sup.config.grasp
        first, second = cfg.fingers
        self.held_pressure = dict(self.pressure)
        self.baseline = {n: frame.centroid(n).copy() for n in (first, second, cfg.target)}
        delta = cfg.stability_delta_pa
        sup.set_pressure(self._chambers(first), self.pressure[first] + delta)
        sup.set_pressure(self._chambers(second), max(0.0, self.pressure[second] - delta))
        sup.set_stage(Stage.STABILITY)

    def _finish_stability(self, frame: FrameView, distances: dict[str, float]) -> None:
        sup = self.sup
        cfg = sup.config
        target = cfg.grasp.target
        for f in cfg.grasp.fingers:
            sup.set_pressure(self._chambers(f), self.held_pressure[f])
        fingers_moved = np.mean([frame.centroid(f) - self.baseline[f]
                                 for f in cfg.grasp.fingers], axis=0)
        target_moved = frame.centroid(target) - self.baseline[target]
        mismatch = float(np.linalg.norm(target_moved - fingers_moved))
        opened = {f: d for f, d in distances.items() if d > cfg.extract.contact_open_px}
        tolerance = cfg.grasp.stability_tolerance_px
        if opened:
            sup.retry(f'unstable grasp: contact opened under perturbation ({fmt(opened)})')
        elif mismatch > tolerance:
            sup.retry(f'unstable grasp: {target} moved {np.linalg.norm(target_moved):.1f} px, '
                      f'the fingers {np.linalg.norm(fingers_moved):.1f} px (mismatch '
                      f'{mismatch:.1f} px > {tolerance} px)')
        else:
            sup.advance(f'grasped {target}, stable under perturbation (mismatch '
                        f'{mismatch:.1f} px); set-points {fmt(self.pressure, "Pa", 0)}')
