"""The figures of a run, on a recorded run whose answers are known (grasp_testing.sample_run)
and on hand-made phase sequences. No ROS graph: the bag is decoded with rosbags."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grasp_bringup.reporting.bag_data import RunData, load_run
from grasp_bringup.reporting.figures import (
    combine,
    compute,
    phase_table,
    polygon_iou,
    segments,
    signed_boundary,
)
from grasp_testing import sample_run

# 36 edge points exactly 0.5 px out, 4 corners 0.5·√2 px out
BOUNDARY = (36 * 0.5 + 4 * math.sqrt(0.5)) / 40


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    path = sample_run.write_sample_run(tmp_path_factory.mktemp('run') / 'bag')
    return load_run(path)


@pytest.fixture(scope='module')
def computed(run):
    return compute(run)


def test_the_bag_decodes_into_every_series(run):
    assert run.scenario == 'touch' and run.seed == '0'
    assert set(run.snakes) == {'finger1', 'block'} and set(run.truth) == {'finger1', 'block'}
    assert len(run.truth['finger1'].by_stamp) == sample_run.FRAMES
    assert len(run.snakes['finger1'].by_stamp) == sample_run.FRAMES - 1
    assert len(run.image_stamps) == sample_run.FRAMES
    assert [p for _, p in run.phases] == ['idle', 'calibrate', 'touch', 'done']
    assert run.contacts.names() == ['finger1|block']
    assert run.probe == {}


def test_phases_take_their_time_and_end_ok(computed):
    figures, _ = computed
    assert figures['success'] is True and figures['final_phase'] == 'done'
    assert figures['phases'] == [
        {'name': 'calibrate', 'ok': True, 'seconds': pytest.approx(0.5, abs=1e-3),
         'attempts': 1},
        {'name': 'touch', 'ok': True, 'seconds': pytest.approx(1.0, abs=1e-3), 'attempts': 1},
    ]


def test_tracking_against_truth_matches_the_grown_outlines(computed):
    figures, details = computed
    finger, block = figures['tracking']['finger1'], figures['tracking']['block']
    assert finger['iou_mean'] == pytest.approx(300 / 341, abs=1e-3)  # 10×30 in 11×31
    assert block['iou_mean'] == pytest.approx(1200 / 1271, abs=1e-3)  # 30×40 in 31×41
    assert finger['boundary_px_mean'] == pytest.approx(BOUNDARY, abs=1e-3)
    assert block['boundary_px_mean'] == pytest.approx(BOUNDARY, abs=1e-3)
    detail = details['tracking']['finger1']
    assert detail['boundary_px_outward_mean'] == pytest.approx(BOUNDARY, abs=1e-3)
    # from the start of calibrate (frame 5, after its stamp) on; frame 30 has no snake
    assert detail['frames'] == sample_run.FRAMES - 6 - 1
    assert detail['frames_without_snake'] == 1


def test_contact_one_frame_late_is_a_delay_of_one(computed):
    figures, details = computed
    assert figures['contact_delay_frames'] == {'finger1|block': 1}
    (onset,) = details['contact_onsets']['finger1|block']
    assert onset['frame'] == 20 and onset['true_stamp_ns'] == sample_run.stamp(20)
    assert onset['true_distance_at_detection_px'] == 0.0


def test_rate_counts_the_frame_that_was_never_processed(computed):
    figures, details = computed
    assert figures['dropped_frames'] == 1
    span = (sample_run.FRAMES - 1) * sample_run.PERIOD_NS / 1e9
    assert figures['fps'] == pytest.approx((sample_run.FRAMES - 2) / span, abs=0.01)
    assert details['rate']['camera_fps'] == pytest.approx(30.0, abs=0.01)


def test_latency_counts_each_frame_once_and_not_the_keep_alive(computed):
    figures, details = computed
    assert figures['latency_ms'] == {'median': 15.0, 'p95': 15.0}
    assert details['latency_source'] == 'recorder'
    # frames 5..59 but 30 caused a command; the re-sends (25 ms later) are not counted
    assert details['latency']['command']['samples'] == sample_run.FRAMES - 5 - 1


def test_the_probe_beside_the_bag_gives_the_latency(tmp_path):
    data = load_run(sample_run.write_sample_run(tmp_path / 'bag', probe_ms=7.5))
    figures, details = compute(data)
    assert figures['latency_ms'] == {'median': 7.5, 'p95': 7.5}
    assert details['latency_source'] == 'probe'
    assert details['latency']['command_recorder']['median'] == 15.0


def _run_with_phases(phases: list[tuple[float, str, int]]) -> RunData:
    """Phases at seconds with an attempt number, one status a phase just after it."""
    data = RunData(path=None)
    for seconds, name, attempt in phases:
        ns = int(seconds * 1e9)
        data.phases.append((ns, name))
        data.supervisor.append((ns + 1000, 0, name, {'phase': name, 'attempt': str(attempt),
                                                     'reason': f'into {name} #{attempt}'}))
    return data


def test_a_regrasp_counts_its_attempts_and_sums_its_time():
    data = _run_with_phases([(0, 'idle', 1), (1, 'calibrate', 1), (3, 'grasp', 1),
                             (5, 'extract', 1), (6, 'grasp', 2), (9, 'extract', 2),
                             (12, 'done', 2)])
    table = phase_table(segments(data))
    assert [(r['name'], r['ok'], r['seconds'], r['attempts'], r['entered']) for r in table] == [
        ('calibrate', True, 2.0, 1, 1), ('grasp', True, 5.0, 2, 2),
        ('extract', True, 4.0, 2, 2)]
    assert table[1]['reason'] == 'into extract #2'


def test_a_failed_phase_is_not_ok_and_a_cut_off_one_runs_to_the_end():
    data = _run_with_phases([(0, 'calibrate', 1), (2, 'touch', 1), (4, 'failed', 1)])
    table = phase_table(segments(data))
    assert [(r['name'], r['ok']) for r in table] == [('calibrate', True), ('touch', False)]
    data = _run_with_phases([(0, 'calibrate', 1), (2, 'touch', 1)])
    table = phase_table(segments(data), end_ns=int(3.5e9))
    assert table[-1]['ok'] is False and table[-1]['seconds'] == 1.5


def test_iou_and_signed_boundary_of_simple_shapes():
    square = sample_run.rectangle(0, 0, 10, 10, inner=9)
    assert polygon_iou(square, square) == pytest.approx(1.0)
    shifted = square + np.array([5.0, 0.0])
    assert polygon_iou(square, shifted) == pytest.approx(50 / 150, abs=1e-3)
    inner = sample_run.rectangle(1, 1, 9, 9, inner=7)
    mean, outward = signed_boundary(inner, square)
    assert mean == pytest.approx(1.0) and outward == pytest.approx(-1.0)
    assert polygon_iou(inner, square) == pytest.approx(0.64, abs=1e-3)


def test_figures_of_several_scenarios_pool_frames_and_keep_the_worst(tmp_path):
    one = compute(load_run(sample_run.write_sample_run(tmp_path / 'a' / 'bag')))
    two = compute(load_run(sample_run.write_sample_run(tmp_path / 'b' / 'bag', probe_ms=5.0)))
    both = combine([('first', *one), ('second', *two)])
    assert both['success'] is True
    assert [p['scenario'] for p in both['phases']] == ['first', 'first', 'second', 'second']
    assert both['tracking']['finger1']['iou_mean'] == pytest.approx(300 / 341, abs=1e-3)
    assert both['dropped_frames'] == 2
    assert both['contact_delay_frames'] == {'finger1|block': 1}
    samples = one[1]['latency_samples']['command'] + two[1]['latency_samples']['command']
    assert both['latency_ms']['median'] == pytest.approx(float(np.median(samples)), abs=0.01)
    assert set(both['scenarios']) == {'first', 'second'}
