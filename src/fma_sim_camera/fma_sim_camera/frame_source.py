"""What the camera node publishes from: a :class:`FrameSource` and what it yields.

Three sources implement it (``sim_source``, ``device_source``, ``file_source``), so the node
is the same ROS shell for all of them: it publishes each :class:`SourceFrame` (image, camera
info, the simulator's truth), logs each :class:`SourceEvent` and turns
:meth:`FrameSource.status` into ``/diagnostics``. No ROS here.

Two kinds of pacing: a *paced* source (the simulator, a file) makes one frame per
:meth:`FrameSource.tick`, called by the node's timer at ``framerate``; a live one (a device)
delivers frames from its own capture thread as the camera produces them, and ignores ticks.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

from fma_sim_camera.camera_calibration import CameraCalibration

Level = Literal['debug', 'info', 'warn', 'error']


class SourceError(RuntimeError):
    """A frame source that cannot be opened; the message says why and what to do."""


@dataclass(frozen=True)
class SourceFrame:
    image: np.ndarray  # (H, W, 3) uint8 RGB
    calibration: CameraCalibration  # the camera info that goes with it
    # When the frame was taken (s in the node clock's epoch), if the source knows better than
    # "now"; None: stamped by the node when it publishes it (every source today).
    stamp: float | None = None
    truth: Mapping[str, np.ndarray] = field(default_factory=dict)  # sim: name -> polygon


@dataclass(frozen=True)
class SourceEvent:
    """Something to log: sources do not log themselves, so they need no ROS."""

    level: Level
    message: str


@dataclass(frozen=True)
class SourceStatus:
    """A snapshot for ``/diagnostics`` (:func:`fma_sim_camera.diagnostics.summarize`)."""

    problem: str = ''  # why no frames come (ERROR); '' when all is well
    ended: str = ''  # why no more frames come though nothing is wrong ('end of file')
    warning: str = ''  # frames come but something is off (WARN), e.g. a calibration
    note: str = ''  # worth saying beside the rate, e.g. that the camera is uncalibrated
    values: Mapping[str, object] = field(default_factory=dict)  # source-specific key/values
    # When set, the node logs the rate it achieves under this name every 10 s (a device).
    rate_label: str = ''


FrameSink = Callable[[SourceFrame], None]
EventSink = Callable[[SourceEvent], None]


class FrameSource(Protocol):
    kind: str  # 'sim', 'device' or 'file': the `source` parameter and hardware_id
    paced: bool  # True: tick() makes the frames; False: start() runs a capture thread

    def start(self, deliver: FrameSink, report: EventSink) -> None:
        """Start producing: frames to ``deliver``, things to log to ``report``."""

    def tick(self) -> None:
        """Paced sources: make one frame now (or nothing: ended, no world)."""

    def status(self) -> SourceStatus:
        """A snapshot, safe to take from another thread than the one delivering frames."""

    def stop(self) -> None:
        """Stop delivering (a capture thread ends; ticks do nothing)."""

    def close(self) -> None:
        """Release the camera or file."""


class UnavailableSource:
    """A source that could not be made (bad `source`, missing file): one error, no frames."""

    paced = False

    def __init__(self, kind: str, problem: str) -> None:
        self.kind = kind
        self.problem = problem

    def start(self, deliver: FrameSink, report: EventSink) -> None:
        report(SourceEvent('error', self.problem))

    def tick(self) -> None:
        pass

    def status(self) -> SourceStatus:
        return SourceStatus(problem=self.problem)

    def stop(self) -> None:
        pass

    def close(self) -> None:
        pass
