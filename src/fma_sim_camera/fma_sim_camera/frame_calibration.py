"""The camera info a device or file source publishes with each frame, from ``camera_info_url``.

With a calibration file, its CameraInfo goes out with every frame as it is. If the frames
have another size the calibration does not fit them: that is a warning, logged once for each
new size and shown in the diagnostics, but the file is still what the user gave. Without a
file, or with one that cannot be used (logged as an error), every frame gets an approximate
pinhole K from its own size (f = width, principal point at the centre, no distortion), which
is good enough for pixel-space tracking but not for measuring: the diagnostics say so.
"""

from __future__ import annotations

from collections.abc import Sequence

from fma_sim_camera.calibration_url import resolve_camera_info_url
from fma_sim_camera.camera_calibration import (
    CalibrationError,
    CameraCalibration,
    load_calibration,
    size_mismatch,
)
from fma_sim_camera.frame_source import SourceEvent
from fma_sim_camera.projection import default_intrinsics

APPROXIMATE = 'approximate K from the image size'
NONE = f'none ({APPROXIMATE}; set camera_info_url)'


class FrameCalibration:
    def __init__(self, calibration: CameraCalibration | None = None, origin: str = '',
                 error: str = '') -> None:
        self.calibration = calibration
        self.origin = origin  # the file it came from
        self.error = error  # why camera_info_url gave no calibration
        self._size: tuple[int, int] | None = None
        self._approximate: CameraCalibration | None = None
        self._mismatch = ''

    @classmethod
    def from_url(cls, url: str, prefixes: Sequence[str] | None = None) -> FrameCalibration:
        """The calibration ``url`` names (``''``: none); a bad one is kept as the error."""
        try:
            path = resolve_camera_info_url(url, prefixes)
            if path is None:
                return cls()
            return cls(load_calibration(path), origin=str(path))
        except CalibrationError as error:
            return cls(error=str(error))

    def start_events(self) -> list[SourceEvent]:
        """What to log once at start: which calibration, or that there is none."""
        calibration = self.calibration
        if calibration is not None:
            name = f' {calibration.camera_name}' if calibration.camera_name else ''
            return [SourceEvent('info', f'camera calibration{name} ({calibration.width}x'
                                        f'{calibration.height}, {calibration.distortion_model})'
                                        f' from {self.origin}')]
        if self.error:
            return [SourceEvent('error', f'{self.error}; camera_info carries an approximate K '
                                         'instead')]
        return [SourceEvent('warn', 'no camera_info_url: camera_info carries an approximate K '
                                    '(f = image width, principal point at the centre, no '
                                    'distortion); set camera_info_url to a calibration file')]

    def for_frame(self, width: int, height: int) -> tuple[CameraCalibration, list[SourceEvent]]:
        """The camera info of a ``width`` x ``height`` frame, and a warning if it is news."""
        events: list[SourceEvent] = []
        size = (width, height)
        changed = size != self._size
        self._size = size
        if self.calibration is not None:
            if changed:
                self._mismatch = size_mismatch(self.calibration, width, height) or ''
                if self._mismatch:
                    events.append(SourceEvent('warn', f'{self._mismatch}; publishing it as it '
                                                      'is'))
            return self.calibration, events
        if changed or self._approximate is None:
            self._approximate = CameraCalibration.pinhole(default_intrinsics(width, height),
                                                          width, height)
        return self._approximate, events

    # ------------------------------------------------------------------ for the diagnostics
    def describe(self) -> str:
        """The ``calibration`` value of the diagnostics."""
        calibration = self.calibration
        if calibration is not None:
            name = calibration.camera_name or 'unnamed camera'
            return f'{self.origin} ({name}, {calibration.width}x{calibration.height})'
        if self.error:
            return f'none: {self.error} ({APPROXIMATE})'
        return NONE

    @property
    def warning(self) -> str:
        """A calibration that was asked for but failed, or does not fit the frames."""
        if self.error:
            return f'camera_info_url failed, {APPROXIMATE}'
        return self._mismatch

    @property
    def note(self) -> str:
        """Uncalibrated by choice (no camera_info_url) is not a warning, but worth saying."""
        if self.calibration is None and not self.error:
            return f'uncalibrated: {APPROXIMATE}'
        return ''
