"""The camera's /diagnostics level and message, the same rules for every source."""

from __future__ import annotations

from fma_sim_camera.diagnostics import summarize
from fma_sim_camera.frame_source import SourceStatus


def test_a_problem_is_an_error_whatever_the_rate():
    status = SourceStatus(problem='cannot open index 3', warning='w', note='n')
    assert summarize(status, 100, 30.0, 30.0) == ('error', 'cannot open index 3')


def test_the_rate_decides_between_ok_and_slow():
    assert summarize(SourceStatus(), 100, 29.5, 30.0) == ('ok', '29.5 fps')
    assert summarize(SourceStatus(), 100, 20.0, 30.0) == \
        ('warn', '20.0 fps, below the requested 30')
    assert summarize(SourceStatus(), 0, 0.0, 30.0) == ('ok', '0.0 fps')  # not started yet


def test_an_end_is_not_slow():
    assert summarize(SourceStatus(ended='end of file'), 40, 0.0, 30.0) == ('ok', 'end of file')


def test_warnings_and_notes_are_appended():
    assert summarize(SourceStatus(warning='bad calibration'), 10, 30.0, 30.0) == \
        ('warn', '30.0 fps; bad calibration')
    assert summarize(SourceStatus(note='uncalibrated'), 10, 30.0, 30.0) == \
        ('ok', '30.0 fps; uncalibrated')
