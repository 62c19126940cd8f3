"""report BAG: report.md, figures.json, the PNG figures, the snapshots and the MP4, from a
recorded run (grasp_testing.sample_run) with raw or compressed camera frames; the machine
load beside every figure; the installed executable as a user runs it."""

from __future__ import annotations

import json
import re
import subprocess

import cv2
import imageio_ffmpeg
import numpy as np
import pytest

from grasp_bringup.reporting import report
from grasp_bringup.reporting.report import default_output, main
from grasp_testing import sample_run

SCHEMA = {'success', 'phases', 'tracking', 'contact_delay_frames', 'fps', 'dropped_frames',
          'latency_ms', 'load'}
LOAD = {'start': [0.52, 0.4, 0.31], 'end': [1.87, 0.9, 0.5], 'cpus': 2}


@pytest.fixture(scope='module')
def reported(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp('run') / 'touch'
    bag = sample_run.write_sample_run(run_dir / 'bag', probe_ms=9.0, load=LOAD)
    assert main([str(bag)]) == 0
    return run_dir


@pytest.fixture(scope='module', params=['png', 'jpeg'])
def reported_compressed(request, tmp_path_factory):
    """The same run with the camera recorded as the demo records it: compressed."""
    run_dir = tmp_path_factory.mktemp(f'run-{request.param}') / 'touch'
    bag = sample_run.write_sample_run(run_dir / 'bag', probe_ms=9.0, camera=request.param)
    assert main([str(bag)]) == 0
    return request.param, run_dir


def test_figures_json_has_the_figures_of_the_issue(reported):
    figures = json.loads((reported / 'figures.json').read_text())
    assert set(figures) >= SCHEMA
    assert figures['success'] is True
    assert [set(p) for p in figures['phases']] == [{'name', 'ok', 'seconds', 'attempts'}] * 2
    assert set(figures['tracking']) == {'finger1', 'block'}
    assert set(figures['tracking']['block']) == {'iou_mean', 'boundary_px_mean'}
    assert figures['contact_delay_frames'] == {'finger1|block': 1}
    assert figures['dropped_frames'] == 1
    assert figures['latency_ms'] == {'median': 9.0, 'p95': 9.0}
    assert figures['details']['latency_source'] == 'probe'


def test_report_md_checks_the_targets_and_links_every_picture(reported):
    text = (reported / 'report.md').read_text()
    assert text.startswith('# Run report: touch')
    rows = [re.split(r'(?<!\\)\|', line)[1:-1] for line in text.splitlines()
            if line.startswith('| ')]
    targets = {row[0].strip(): row[3].strip() for row in rows if len(row) == 4}
    # finger1's snake sits 0.5 px wide of a 10 px finger: IoU 0.88, below the target
    assert targets['mean IoU, every object'] == '**not met**'
    assert targets['mean boundary error, every object'] == 'met'
    assert targets['no dropped frames'] == '**not met**'
    assert targets['end-to-end latency, image stamp to valve command, median'] == 'met'
    assert targets['contact detected within one frame of the true contact'] == 'met'
    assert '| finger1\\|block | 20 | 1 | 0.000 |' in text  # the pair's own row
    for picture in ('timeline.png', 'distances.png', 'tracking.png', 'snapshots.png',
                    'debug.mp4'):
        assert f']({picture})' in text
        assert (reported / picture).stat().st_size > 0


def test_pictures_are_images_and_a_snapshot_is_taken_at_each_phase_change(reported):
    for name in ('timeline.png', 'distances.png', 'tracking.png', 'snapshots.png'):
        assert cv2.imread(str(reported / name)) is not None, name
    snapshots = sorted(p.name for p in reported.glob('snapshot_*.png'))
    assert snapshots == ['snapshot_00_idle.png', 'snapshot_01_calibrate.png',
                         'snapshot_02_touch.png', 'snapshot_03_done.png']
    frame = cv2.imread(str(reported / 'snapshot_02_touch.png'))
    assert frame.shape == (120, 160, 3)


def test_the_video_is_h264_with_every_frame(reported):
    """H.264 (browsers and GitHub play it; OpenCV's mp4v, FMP4, they do not)."""
    reader = imageio_ffmpeg.read_frames(str(reported / 'debug.mp4'))
    try:
        meta = next(reader)
    finally:
        reader.close()
    assert meta['codec'] == 'h264' and meta['pix_fmt'].startswith('yuv420p')
    capture = cv2.VideoCapture(str(reported / 'debug.mp4'))
    try:
        assert capture.isOpened()
        assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == sample_run.FRAMES
        ok, frame = capture.read()
        assert ok and frame.shape == (120, 160, 3)
    finally:
        capture.release()
    assert 'h264 (libx264)' in (reported / 'report.md').read_text()


def test_without_a_video_encoder_the_report_is_complete_and_says_why(tmp_path, monkeypatch,
                                                                      capsys):
    bag = sample_run.write_sample_run(tmp_path / 'touch' / 'bag')
    monkeypatch.setattr(report, 'find_encoder',
                        lambda: (None, 'no ffmpeg found: pip install imageio-ffmpeg'))
    assert main([str(bag)]) == 0
    out = tmp_path / 'touch'
    assert not list(out.glob('debug.*'))
    assert 'report: no video: no ffmpeg found' in capsys.readouterr().out
    text = (out / 'report.md').read_text()
    assert 'not written: no ffmpeg found: pip install imageio-ffmpeg' in text
    assert (out / 'snapshots.png').is_file() and (out / 'figures.json').is_file()


def test_a_bag_with_compressed_frames_gets_the_same_figures_snapshots_and_video(
        reported, reported_compressed):
    kind, run_dir = reported_compressed
    raw = json.loads((reported / 'figures.json').read_text())
    compressed = json.loads((run_dir / 'figures.json').read_text())
    for key in SCHEMA - {'load'}:
        assert compressed[key] == raw[key], key
    assert compressed['details']['rate'] == raw['details']['rate']  # frames known by stamp
    text = (run_dir / 'report.md').read_text()
    assert '- camera frames: `/camera/image_raw/compressed` (60)' in text
    snapshots = sorted(p.name for p in run_dir.glob('snapshot_*.png'))
    assert snapshots == sorted(p.name for p in reported.glob('snapshot_*.png'))
    for name in snapshots:
        mine = cv2.imread(str(run_dir / name)).astype(int)
        theirs = cv2.imread(str(reported / name)).astype(int)
        difference = np.abs(mine - theirs).mean()
        assert difference == 0 if kind == 'png' else difference < 3.0, (name, difference)
    capture = cv2.VideoCapture(str(run_dir / 'debug.mp4'))
    try:
        assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == sample_run.FRAMES
    finally:
        capture.release()


def test_every_figure_carries_the_load_it_was_measured_under(reported, tmp_path):
    figures = json.loads((reported / 'figures.json').read_text())
    assert figures['load'] == {**LOAD, 'background_load': 0}
    text = (reported / 'report.md').read_text()
    sentence = ('machine load (load average over 1/5/15 min): 0.52/0.40/0.31 at the start, '
                '1.87/0.90/0.50 at the end, on 2 CPUs')
    assert f'- {sentence}' in text  # the run's header
    assert f'- under this {sentence}' in text  # beside the rate and latency
    # a bag the demo did not record (no run.json beside it): said, not guessed
    bag = sample_run.write_sample_run(tmp_path / 'other' / 'bag')
    assert main([str(bag), '--no-video']) == 0
    assert json.loads((tmp_path / 'other' / 'figures.json').read_text())['load'] is None
    assert 'machine load: not recorded' in (tmp_path / 'other' / 'report.md').read_text()


def test_the_joint_report_carries_each_scenarios_load(tmp_path, capsys):
    first = {'start': [0.1, 0.2, 0.3], 'end': [2.5, 1.0, 0.5], 'cpus': 2}
    second = {'start': [2.0, 1.1, 0.6], 'end': [1.5, 1.2, 0.7], 'cpus': 2}
    bags = [sample_run.write_sample_run(tmp_path / name / 'bag', load=load)
            for name, load in (('a', first), ('b', second))]
    assert main([*map(str, bags), '--output', str(tmp_path), '--no-video']) == 0
    joint = json.loads((tmp_path / 'figures.json').read_text())
    assert joint['load'] == {'start': [0.1, 0.2, 0.3], 'end': [1.5, 1.2, 0.7], 'cpus': 2,
                             'background_load': 0, 'peak_1min': 2.5}
    text = (tmp_path / 'report.md').read_text()
    assert '0.10/0.20/0.30 at the start, 1.50/1.20/0.70 at the end, on 2 CPUs' in text
    assert '| 2.00 → 1.50 (2 CPUs) |' in text  # the table row of the second scenario
    assert 'load 0.10 → 2.50 (2 CPUs)' in capsys.readouterr().out


def test_a_background_load_is_stated_beside_the_figures(tmp_path):
    load = {'start': [1.1, 0.5, 0.3], 'end': [2.2, 1.0, 0.5], 'cpus': 2, 'background_load': 1}
    bag = sample_run.write_sample_run(tmp_path / 'busy' / 'bag', load=load)
    assert main([str(bag), '--no-video']) == 0
    assert json.loads((tmp_path / 'busy' / 'figures.json').read_text())['load'] == load
    text = (tmp_path / 'busy' / 'report.md').read_text()
    assert "on 2 CPUs, with 1 busy-loop process of the demo's beside the graph" in text


def test_several_bags_get_a_joint_report(tmp_path):
    bags = [sample_run.write_sample_run(tmp_path / name / 'bag') for name in ('a', 'b')]
    assert main([*map(str, bags), '--output', str(tmp_path), '--no-video']) == 0
    joint = json.loads((tmp_path / 'figures.json').read_text())
    assert set(joint) >= SCHEMA and set(joint['scenarios']) == {'touch'}  # both say touch
    assert (tmp_path / 'a' / 'report.md').is_file() and (tmp_path / 'b' / 'report.md').is_file()
    assert not (tmp_path / 'a' / 'debug.mp4').exists()
    text = (tmp_path / 'report.md').read_text()
    assert '(a/report.md)' in text and '(b/report.md)' in text


def test_output_beside_a_demo_bag_or_next_to_any_other(tmp_path):
    assert default_output(tmp_path / 'touch' / 'bag') == tmp_path / 'touch'
    assert default_output(tmp_path / 'my_run') == tmp_path / 'my_run-report'


def test_the_installed_report_says_what_is_wrong_with_a_bad_bag(tmp_path):
    from grasp_bringup.processes import installed_executable

    exe = installed_executable('grasp_bringup', 'report')
    missing = subprocess.run([exe, str(tmp_path / 'nothing')], capture_output=True, text=True,
                             timeout=60)
    assert missing.returncode == 2
    assert 'report: error:' in missing.stderr and 'Traceback' not in missing.stderr
    (tmp_path / 'not_a_bag').mkdir()
    (tmp_path / 'not_a_bag' / 'x.txt').write_text('hello')
    junk = subprocess.run([exe, str(tmp_path / 'not_a_bag')], capture_output=True, text=True,
                          timeout=60)
    assert junk.returncode == 2 and 'Traceback' not in junk.stderr
