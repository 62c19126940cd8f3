"""A live camera (V4L2 device path or OpenCV index) that survives being unplugged.

:meth:`DeviceSource.poll` opens the device when a retry is due, reads a frame when it is
open, and turns every failure into an event (a message with a level) plus a retry after a
back-off that doubles from ``retry_initial`` to ``retry_max`` seconds. Nothing here raises on
a missing or failing camera, and the rate the camera really delivers is measured, not
assumed. As a :class:`~fma_sim_camera.frame_source.FrameSource`, :meth:`DeviceSource.start`
runs ``poll`` in a :class:`~fma_sim_camera.capture_thread.CaptureThread` and delivers each
frame as it arrives.
"""

from __future__ import annotations

from collections.abc import Callable
import os
import re
import time

import cv2
import numpy as np

from fma_sim_camera.capture_thread import CaptureThread
from fma_sim_camera.frame_calibration import FrameCalibration
from fma_sim_camera.frame_source import (
    EventSink,
    FrameSink,
    SourceEvent,
    SourceFrame,
    SourceStatus,
)
from fma_sim_camera.rate_meter import RateMeter

__all__ = ['DeviceSource', 'RateMeter', 'parse_device']


def parse_device(text: str | int) -> int | str:
    """``"0"`` or ``0`` → index 0; anything else (``/dev/video0``, a URL) stays a string."""
    if isinstance(text, int):
        return text
    stripped = str(text).strip()
    return int(stripped) if re.fullmatch(r'\d+', stripped) else stripped


class DeviceSource:
    """The ``device`` source: a camera read in a capture thread, reopened when it fails."""

    kind = 'device'
    paced = False

    def __init__(
        self,
        device: str | int,
        width: int = 640,
        height: int = 480,
        framerate: float = 30.0,
        fourcc: str = '',
        retry_initial: float = 0.5,
        retry_max: float = 8.0,
        camera_info_url: str = '',
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.device = parse_device(device)
        if self.device == '':
            raise ValueError('video_device is empty: give a path such as /dev/video0 or an index')
        if fourcc and len(fourcc) != 4:
            raise ValueError(f'fourcc must have 4 characters (such as MJPG), got {fourcc!r}')
        self.width = width
        self.height = height
        self.framerate = framerate
        self.fourcc = fourcc
        self.retry_initial = retry_initial
        self.retry_max = retry_max
        self.clock = clock
        self.calibration = FrameCalibration.from_url(camera_info_url)
        self.rate = RateMeter()
        self.frames = 0
        self.attempts = 0
        self.failures = 0
        self.losses = 0
        self.frame_size: tuple[int, int] | None = None
        self.last_error = ''
        self._capture: cv2.VideoCapture | None = None
        self._backoff = retry_initial
        self._next_attempt = clock()
        self._failed_before = False
        self._warned_at_max = False
        self._problem = ''  # the last error while no frames come, for /diagnostics
        self._thread: CaptureThread[np.ndarray] | None = None
        self._deliver: FrameSink | None = None
        self._report: EventSink | None = None

    @property
    def is_open(self) -> bool:
        return self._capture is not None

    @property
    def name(self) -> str:
        return f'index {self.device}' if isinstance(self.device, int) else str(self.device)

    def seconds_until_retry(self) -> float:
        return 0.0 if self.is_open else max(0.0, self._next_attempt - self.clock())

    def poll(self) -> tuple[np.ndarray | None, list[SourceEvent]]:
        """Open if due, else read one frame. Returns (RGB frame or None, events)."""
        events: list[SourceEvent] = []
        if self._capture is None:
            if self.clock() < self._next_attempt:
                return None, events
            self._open(events)
            if self._capture is None:
                return None, events
        ok, frame = self._capture.read()
        if not ok or frame is None:
            self.losses += 1
            self._release()
            self._fail(events, f'{self.name} stopped delivering frames (unplugged?)')
            return None, events
        now = self.clock()
        self.frames += 1
        self.rate.tick(now)
        self._backoff = self.retry_initial
        self._failed_before = False
        self._warned_at_max = False
        size = (frame.shape[1], frame.shape[0])
        if size != self.frame_size:
            if self.frame_size is None and size != (self.width, self.height):
                events.append(SourceEvent(
                    'warn', f'{self.name} delivers {size[0]}x{size[1]}, not the requested '
                    f'{self.width}x{self.height}; publishing what it delivers'))
            self.frame_size = size
        if frame.ndim == 2:
            return cv2.cvtColor(frame, cv2.COLOR_GRAY2RGB), events
        return cv2.cvtColor(frame, cv2.COLOR_BGR2RGB), events

    def _open(self, events: list[SourceEvent]) -> None:
        self.attempts += 1
        device = self.device
        if isinstance(device, str) and device.startswith('/dev/') and not os.path.exists(device):
            self._fail(events, f'video device {device} does not exist (camera not plugged in?)')
            return
        v4l2 = isinstance(device, int) or (isinstance(device, str) and device.startswith('/dev/'))
        backend = cv2.CAP_V4L2 if v4l2 and hasattr(cv2, 'CAP_V4L2') else cv2.CAP_ANY
        capture = cv2.VideoCapture(device, backend)
        if not capture.isOpened():
            capture.release()
            hint = (' (busy, not a capture device, or no permission: is the user in the '
                    'group video?)' if v4l2 else '')
            self._fail(events, f'cannot open {self.name}{hint}')
            return
        if self.fourcc:
            capture.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter_fourcc(*self.fourcc))
        capture.set(cv2.CAP_PROP_FRAME_WIDTH, self.width)
        capture.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height)
        capture.set(cv2.CAP_PROP_FPS, self.framerate)
        capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # the freshest frame, not a stale backlog
        self._capture = capture
        self.rate.reset()
        self.frame_size = None
        reported = capture.get(cv2.CAP_PROP_FPS)
        again = ' again' if self._failed_before else ''
        events.append(SourceEvent(
            'info', f'opened {self.name}{again}: asked {self.width}x{self.height} at '
            f'{self.framerate:g} fps, the driver reports '
            f'{int(capture.get(cv2.CAP_PROP_FRAME_WIDTH))}x'
            f'{int(capture.get(cv2.CAP_PROP_FRAME_HEIGHT))} at {reported:g} fps'))

    def _fail(self, events: list[SourceEvent], reason: str) -> None:
        self.failures += 1
        delay = self._backoff
        self._next_attempt = self.clock() + delay
        self._backoff = min(self._backoff * 2.0, self.retry_max)
        message = f'{reason}; retrying in {delay:.1f} s'
        # One clear error for each new problem, quieter reminders while it lasts.
        if not self._failed_before or reason != self.last_error:
            events.append(SourceEvent('error', message))
        elif delay >= self.retry_max and not self._warned_at_max:
            events.append(SourceEvent(
                'warn', f'{reason}; still failing after {self.attempts} attempts, retrying '
                f'every {self.retry_max:.1f} s'))
            self._warned_at_max = True
        else:
            events.append(SourceEvent('debug', message))
        self._failed_before = True
        self.last_error = reason

    def _release(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None
        self.rate.reset()

    # ------------------------------------------------------------------ FrameSource
    def start(self, deliver: FrameSink, report: EventSink) -> None:
        self._deliver, self._report = deliver, report
        for event in self.calibration.start_events():
            report(event)
        self._thread = CaptureThread(self.name, self.poll, self.seconds_until_retry,
                                     self._recover, self._release, self._on_frame,
                                     self._on_event)
        self._thread.start()

    def tick(self) -> None:
        pass  # the capture thread delivers frames as the camera produces them

    def status(self) -> SourceStatus:
        values: dict[str, object] = {
            'device': self.name, 'open': self.is_open, 'attempts': self.attempts,
            'failures': self.failures, 'losses': self.losses,
            'retry_in': f'{self.seconds_until_retry():.1f}', 'last_error': self.last_error}
        if self.frame_size:
            values['frame_size'] = f'{self.frame_size[0]}x{self.frame_size[1]}'
        values['calibration'] = self.calibration.describe()
        return SourceStatus(problem=self._problem, warning=self.calibration.warning,
                            note=self.calibration.note, values=values,
                            rate_label=self.name if self.is_open else '')

    def stop(self) -> None:
        if self._thread is not None:
            self._thread.stop()

    def close(self) -> None:
        """Stop the capture thread, then release the device (the thread's, if it is stuck)."""
        self.stop()
        if self._thread is None or not self._thread.running:
            self._release()

    def _on_frame(self, frame: np.ndarray) -> None:
        self._problem = ''
        calibration, events = self.calibration.for_frame(frame.shape[1], frame.shape[0])
        for event in events:
            self._on_event(event)
        if self._deliver is not None:
            self._deliver(SourceFrame(frame, calibration))

    def _on_event(self, event: SourceEvent) -> None:
        if event.level == 'error':
            self._problem = event.message
        if self._report is not None:
            self._report(event)

    def _recover(self) -> float:
        """After an unexpected error: release the device, wait the longest back-off."""
        self._release()
        return self.retry_max
