"""Calibrate: pulse each chamber, watch the finger move, choose the chambers towards the target.

Chamber a, then b, then c of every finger in use is pulsed (the fingers together), then
vented to settle; each pulse's centroid motion over its pressure is that chamber's gain, and
:func:`~grasp_supervisor.calibration.choose_chambers` picks each finger's set for its task.
"""

from __future__ import annotations

import numpy as np

from grasp_common.chambers import CHAMBER_SUFFIXES, finger_of
from grasp_supervisor.calibration import chamber_gain, choose_chambers
from grasp_supervisor.geometry import direction_towards
from grasp_supervisor.phases.base import PhaseLogic
from grasp_supervisor.phases.command import Phase, Stage
from grasp_supervisor.phases.frame_view import FrameView
from grasp_supervisor.phases.progress import ProgressTable

# A pulse counts as measured through the pressure gauge only when the gauge shows at least
# this fraction of the commanded pulse; otherwise the set-point is the best estimate.
MIN_GAUGE_FRACTION = 0.2


class CalibratePhase(PhaseLogic):
    """Learn each chamber's image gain; the later phases inflate the chambers chosen here."""

    phase = Phase.CALIBRATE
    task = 'calibrate'
    active = True
    commanding = True
    first_stage = Stage.BASELINE
    # Within one chamber suffix's pulse; the phase counts the suffixes (see ``_progress``).
    progress_table = ProgressTable({
        Stage.BASELINE: (0.0, 0.0),
        Stage.PULSE: (0.0, 0.5),
        Stage.SETTLE: (0.5, 0.5),
    })

    def enter(self, stage: Stage | None = None) -> None:
        self.pairs = self.sup.finger_targets()  # (task, finger, target)
        self.fingers = list(dict.fromkeys(f for _, f, _ in self.pairs))
        self.index = 0  # which chamber suffix is being pulsed
        self.initial: dict[str, np.ndarray] = {}  # every snake, on the first frame
        self.baseline: dict[str, np.ndarray] = {}  # finger centroids before this pulse
        self.gains: dict[str, np.ndarray] = {}  # px/Pa per pulsed chamber
        super().enter(stage)

    def timeout_s(self) -> float:
        return self.sup.config.calibration.timeout_s

    def needed_objects(self) -> tuple[str, ...]:
        return self.sup.config.objects()

    def step(self, frame: FrameView, dt: float) -> None:
        sup = self.sup
        if not self.initial:
            self.initial = {name: frame.polygon(name) for name in sup.config.objects()}
        for _, finger, target in self.pairs:
            sup.note_distance(finger, target, frame.distance(finger, target))
        stages = {Stage.BASELINE: self._start_pulse, Stage.PULSE: self._pulse,
                  Stage.SETTLE: self._settle}
        stages[sup.stage](frame)
        if self.is_current:
            sup.progress = self._progress()

    # ---------------------------------------------------------------- stages

    def _pulse(self, frame: FrameView) -> None:
        """Pulse for ``pulse_s``, or until a finger touches its target (it must not push)."""
        cfg = self.sup.config
        touching = any(frame.distance(f, t) < cfg.contact_threshold_px
                       for _, f, t in self.pairs)
        if self.sup.elapsed_in_stage() >= cfg.calibration.pulse_s or touching:
            self._measure_pulse(frame)
            self.sup.set_stage(Stage.SETTLE)

    def _settle(self, frame: FrameView) -> None:
        """Vented for ``settle_s``: then the next chamber suffix, or choose and hand over."""
        if self.sup.elapsed_in_stage() < self.sup.config.calibration.settle_s:
            return
        self.index += 1
        if self.index < len(CHAMBER_SUFFIXES):
            self._start_pulse(frame)
        else:
            self._finish()

    # ---------------------------------------------------------------- the work

    def _pulsed(self) -> tuple[str, ...]:
        suffix = CHAMBER_SUFFIXES[self.index]
        return tuple(f'{finger}_{suffix}' for finger in self.fingers)

    def _start_pulse(self, frame: FrameView) -> None:
        """Remember where the fingers are, then inflate chamber ``index`` of each finger."""
        self.baseline = {f: frame.centroid(f).copy() for f in self.fingers}
        self.sup.clear_setpoints()
        self.sup.set_pressure(self._pulsed(), self.sup.config.calibration.pulse_pa)
        self.sup.set_stage(Stage.PULSE)

    def _measure_pulse(self, frame: FrameView) -> None:
        """Gain of each pulsed chamber: finger motion over the pressure that caused it."""
        pulse_pa = self.sup.config.calibration.pulse_pa
        for chamber in self._pulsed():
            finger = finger_of(chamber)
            displacement = frame.centroid(finger) - self.baseline[finger]
            pressure = pulse_pa
            measured = (self.sup.pressures or {}).get(chamber)
            if measured is not None and measured >= MIN_GAUGE_FRACTION * pulse_pa:
                pressure = float(measured)
            self.gains[chamber] = chamber_gain(displacement, pressure)
        self.sup.clear_setpoints()

    def _finish(self) -> None:
        sup = self.sup
        cfg = sup.config.calibration
        for task, finger, target in self.pairs:
            direction = direction_towards(self.initial[finger], self.initial[target])
            gains = {c: g for c, g in self.gains.items() if finger_of(c) == finger}
            fallback = sup.choices[(task, finger)].chambers
            sup.choices[(task, finger)] = choose_chambers(
                finger, target, gains, direction, cfg.pulse_pa, cfg.min_motion_px,
                cfg.min_alignment, fallback)
        sup.clear_setpoints()
        summary = '; '.join(c.describe() for c in sup.choices.values())
        sup.advance(f'calibrated: {summary}')

    def _progress(self) -> float:
        """Suffixes pulsed so far, plus how far the current pulse (and its settling) has got."""
        cfg = self.sup.config.calibration
        durations = {Stage.PULSE: cfg.pulse_s, Stage.SETTLE: cfg.settle_s}
        duration = durations.get(self.sup.stage)
        done = 0.0 if duration is None else self.elapsed_fraction(duration)
        return (self.index + self.progress(done)) / len(CHAMBER_SUFFIXES)
