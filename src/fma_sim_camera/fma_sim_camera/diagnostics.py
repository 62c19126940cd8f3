"""The level and message of the camera's ``/diagnostics`` status, from a source's snapshot.

Pure, so the rules are the same for every source: an error says why no frames come; a rate
well below the requested one is a warning (the camera or the machine cannot keep up); a
warning of the source (a calibration that failed or does not fit) is one too.
"""

from __future__ import annotations

from typing import Literal

from fma_sim_camera.frame_source import SourceStatus

DiagnosticLevel = Literal['ok', 'warn', 'error']

#: Below this share of the requested rate the camera is reported as too slow.
SLOW = 0.8


def summarize(status: SourceStatus, published: int, achieved: float,
              requested: float) -> tuple[DiagnosticLevel, str]:
    """(level, message) of a source with ``published`` frames so far at ``achieved`` fps."""
    if status.problem:
        return 'error', status.problem
    level: DiagnosticLevel
    if status.ended:
        level, message = 'ok', status.ended
    elif published and achieved < SLOW * requested:
        level, message = 'warn', f'{achieved:.1f} fps, below the requested {requested:g}'
    else:
        level, message = 'ok', f'{achieved:.1f} fps'
    if status.warning:
        level, message = 'warn', f'{message}; {status.warning}'
    if status.note:
        message = f'{message}; {status.note}'
    return level, message
