"""report BAG: report.md, figures.json, the PNG figures, the snapshots and the MP4, from a
recorded run (grasp_bringup.sample_run); the installed executable as a user runs it."""

from __future__ import annotations

import json
import re
import subprocess

import cv2
import pytest

from grasp_bringup.reporting.report import default_output, main
from grasp_testing import sample_run

SCHEMA = {'success', 'phases', 'tracking', 'contact_delay_frames', 'fps', 'dropped_frames',
          'latency_ms'}


@pytest.fixture(scope='module')
def reported(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp('run') / 'touch'
    bag = sample_run.write_sample_run(run_dir / 'bag', probe_ms=9.0)
    assert main([str(bag)]) == 0
    return run_dir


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


def test_the_video_has_every_frame(reported):
    capture = cv2.VideoCapture(str(reported / 'debug.mp4'))
    try:
        assert capture.isOpened()
        assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == sample_run.FRAMES
        ok, frame = capture.read()
        assert ok and frame.shape == (120, 160, 3)
    finally:
        capture.release()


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
