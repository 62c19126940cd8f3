"""Touch (section V): ramp one finger's chambers until its snake touches the target's."""

from __future__ import annotations

from grasp_supervisor.phases.base import PhaseLogic
from grasp_supervisor.phases.command import Phase, Stage
from grasp_supervisor.phases.frame_view import FrameView
from grasp_supervisor.phases.progress import ProgressTable


class TouchPhase(PhaseLogic):
    """Approach until the gap is below ``contact_threshold_px``, then hand over (done holds)."""

    phase = Phase.TOUCH
    task = 'touch'
    active = True
    commanding = True
    first_stage = Stage.APPROACH
    # The approach is all of it: progress is the fraction of the first gap closed.
    progress_table = ProgressTable({Stage.APPROACH: (0.0, 1.0)})

    def enter(self, stage: Stage | None = None) -> None:
        self.pressure = 0.0
        self.start_distance: float | None = None
        super().enter(stage)

    def timeout_s(self) -> float:
        return self.sup.config.touch.timeout_s

    def needed_objects(self) -> tuple[str, ...]:
        cfg = self.sup.config.touch
        return (cfg.finger, cfg.target)

    def step(self, frame: FrameView, dt: float) -> None:
        sup = self.sup
        cfg = sup.config
        finger, target = cfg.touch.finger, cfg.touch.target
        chambers = sup.choices[('touch', finger)].chambers
        distance = frame.distance(finger, target)
        sup.note_distance(finger, target, distance)
        if self.start_distance is None:
            self.start_distance = max(distance, cfg.contact_threshold_px)
        sup.progress = self.progress(1.0 - distance / self.start_distance)
        if distance < cfg.contact_threshold_px:
            sup.advance(f'touch: {finger} touches {target} ({distance:.2f} px < '
                        f'{cfg.contact_threshold_px} px) at {self.pressure:.0f} Pa '
                        f'on {", ".join(chambers)}; holding')
            return
        self.pressure = self.ramp(self.pressure, distance, cfg.touch.ramp, chambers)
        sup.set_pressure(chambers, self.pressure)
