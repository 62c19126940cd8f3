"""Frames from a video file or a folder of images, for replaying recorded footage.

A folder plays its images (png, jpg, jpeg, bmp, tif, tiff) in name order. Frames come out
RGB; pacing is the caller's (the camera node's timer ticks at ``framerate``). At the end the
source either starts again (``loop``) or reports once that it has ended.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from fma_sim_camera.frame_calibration import FrameCalibration
from fma_sim_camera.frame_source import (
    EventSink,
    FrameSink,
    SourceError,
    SourceEvent,
    SourceFrame,
    SourceStatus,
)

__all__ = ['IMAGE_SUFFIXES', 'FileSource', 'SourceError']

IMAGE_SUFFIXES = ('.png', '.jpg', '.jpeg', '.bmp', '.tif', '.tiff')


def _rgb(frame: np.ndarray) -> np.ndarray:
    if frame.ndim == 2:
        return cv2.cvtColor(frame, cv2.COLOR_GRAY2RGB)
    if frame.shape[2] == 4:
        return cv2.cvtColor(frame, cv2.COLOR_BGRA2RGB)
    return cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)


class FileSource:
    """Plays ``path`` (a video file or an image folder) frame by frame.

    ``framerate`` is the rate the caller ticks at, for the log only; ``camera_info_url``
    the calibration of the camera that recorded it (:mod:`~fma_sim_camera.calibration_url`).
    """

    kind = 'file'
    paced = True

    def __init__(self, path: str | Path, loop: bool = True, framerate: float = 30.0,
                 camera_info_url: str = '') -> None:
        text = str(path).strip()
        if not text:
            raise SourceError('no file given: set `file` to a video file or an image folder')
        self.path = Path(text).expanduser()
        self.loop = loop
        self.frames_read = 0
        self.loops = 0
        self.skipped: list[str] = []
        self._capture: cv2.VideoCapture | None = None
        self._images: list[Path] = []
        self._position = 0
        self.framerate = framerate
        self.calibration = FrameCalibration.from_url(camera_info_url)
        self._ended = False
        self._deliver: FrameSink | None = None
        self._report: EventSink | None = None
        if self.path.is_dir():
            self._images = sorted(p for p in self.path.iterdir()
                                  if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
            if not self._images:
                raise SourceError(f'image folder {self.path} holds no '
                                  f'{"/".join(s[1:] for s in IMAGE_SUFFIXES)} images')
            if self._read_image(self._images[0]) is None:
                raise SourceError(f'cannot read the image {self._images[0]}')
        elif self.path.is_file():
            self._open_video()
        else:
            raise SourceError(f'file {self.path} does not exist')

    @property
    def is_folder(self) -> bool:
        return bool(self._images)

    def _open_video(self) -> None:
        capture = cv2.VideoCapture(str(self.path))
        ok = capture.isOpened()
        if ok:
            ok, _ = capture.read()
            capture.release()
            capture = cv2.VideoCapture(str(self.path))
        if not ok:
            capture.release()
            raise SourceError(f'cannot decode {self.path} as a video (OpenCV/FFmpeg could not '
                              'read a frame); give a video file or a folder of images')
        self._capture = capture

    @staticmethod
    def _read_image(path: Path) -> np.ndarray | None:
        frame = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if frame is None:
            return None
        if frame.dtype != np.uint8:
            frame = cv2.convertScaleAbs(frame, alpha=255.0 / max(float(frame.max()), 1.0))
        return _rgb(frame)

    @property
    def nominal_rate(self) -> float | None:
        """The rate recorded in a video file (frames/s), if it has one."""
        if self._capture is None:
            return None
        fps = float(self._capture.get(cv2.CAP_PROP_FPS))
        return fps if fps > 0.0 else None

    def next_frame(self) -> np.ndarray | None:
        """The next RGB frame, or None once the end is reached without ``loop``."""
        for _attempt in range(2):
            frame = self._next_video() if self._capture is not None else self._next_image()
            if frame is not None:
                self.frames_read += 1
                return frame
            if not self.loop or self.frames_read == 0:
                return None
            self.loops += 1
            self._rewind()
        return None

    def _next_video(self) -> np.ndarray | None:
        assert self._capture is not None
        ok, frame = self._capture.read()
        return _rgb(frame) if ok else None

    def _next_image(self) -> np.ndarray | None:
        while self._position < len(self._images):
            path = self._images[self._position]
            self._position += 1
            frame = self._read_image(path)
            if frame is not None:
                return frame
            self.skipped.append(str(path))
        return None

    def _rewind(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = cv2.VideoCapture(str(self.path))
        self._position = 0

    def close(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None

    # ------------------------------------------------------------------ FrameSource
    def start(self, deliver: FrameSink, report: EventSink) -> None:
        self._deliver, self._report = deliver, report
        for event in self.calibration.start_events():
            report(event)
        kind = 'image folder' if self.is_folder else 'video'
        report(SourceEvent('info', f'playing {kind} {self.path} at {self.framerate:g} fps'
                                   f'{" in a loop" if self.loop else ""}'))

    def tick(self) -> None:
        if self._deliver is None or self._ended:
            return
        frame = self.next_frame()
        if frame is None:
            self._ended = True
            if self._report is not None:
                self._report(SourceEvent(
                    'info', f'end of {self.path} (loop is off): no more frames'))
            return
        calibration, events = self.calibration.for_frame(frame.shape[1], frame.shape[0])
        for event in events:
            if self._report is not None:
                self._report(event)
        self._deliver(SourceFrame(frame, calibration))

    def status(self) -> SourceStatus:
        return SourceStatus(ended='end of file' if self._ended else '',
                            warning=self.calibration.warning, note=self.calibration.note,
                            values={'file': str(self.path), 'loops': self.loops,
                                    'skipped': len(self.skipped),
                                    'calibration': self.calibration.describe()})

    def stop(self) -> None:
        self._deliver = None

    @property
    def ended(self) -> bool:
        """The end was reached without ``loop``: no more frames until loop is turned on."""
        return self._ended

    def set_loop(self, loop: bool) -> None:
        """Turn looping on or off; on, a playback that had ended starts again."""
        self.loop = loop
        if loop:
            self._ended = False
