"""The camera calibration YAML parser and the URL forms of camera_info_url."""

from __future__ import annotations

from pathlib import Path
import re

import numpy as np
import pytest
import yaml

from fma_sim_camera.calibration_url import resolve_camera_info_url
from fma_sim_camera.camera_calibration import (
    CalibrationError,
    CameraCalibration,
    load_calibration,
    parse_calibration,
    size_mismatch,
)
from fma_sim_camera.frame_calibration import FrameCalibration

# What `camera_calibration` writes (its Python calibrator's layout and number format).
GOOD = """\
image_width: 96
image_height: 64
camera_name: test_cam
camera_matrix:
  rows: 3
  cols: 3
  data: [101.5, 0.000000, 47.25, 0.000000, 102.0, 31.75, 0.000000, 0.000000, 1.000000]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.125, 0.0625, 0.001, -0.002, 0.000000]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.000000, 0.000000, 0.000000, 0.000000, 1.000000, 0.000000, 0.000000, 0.000000, 1.000000]
projection_matrix:
  rows: 3
  cols: 4
  data: [99.0, 0.000000, 47.0, 0.000000, 0.000000, 100.0, 31.5, 0.000000, 0.000000, 0.000000, 1.000000, 0.000000]
"""  # noqa: E501


def edited(**changes) -> str:
    document = yaml.safe_load(GOOD)
    for key, value in changes.items():
        if value is None:
            del document[key]
        else:
            document[key] = value
    return yaml.safe_dump(document)


def test_a_good_file_gives_every_field(tmp_path):
    path = tmp_path / 'cam.yaml'
    path.write_text(GOOD)
    calibration = load_calibration(path)
    assert (calibration.width, calibration.height) == (96, 64)
    assert calibration.camera_name == 'test_cam'
    assert calibration.distortion_model == 'plumb_bob'
    assert calibration.k == (101.5, 0.0, 47.25, 0.0, 102.0, 31.75, 0.0, 0.0, 1.0)
    assert calibration.d == (-0.125, 0.0625, 0.001, -0.002, 0.0)
    assert calibration.r == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    assert calibration.p == (99.0, 0.0, 47.0, 0.0, 0.0, 100.0, 31.5, 0.0, 0.0, 0.0, 1.0, 0.0)
    assert calibration.camera_matrix()[1, 2] == 31.75
    assert size_mismatch(calibration, 96, 64) is None


def test_forms_other_writers_use_are_read():
    # yaml-cpp (camera_calibration_parsers) writes small numbers as 1e-05, which YAML 1.1
    # reads as a string; a nameless camera is allowed; other models take any count.
    text = edited(camera_name=None, distortion_model='fisheye_custom',
                  distortion_coefficients={'rows': 1, 'cols': 2, 'data': ['1e-05', -3]})
    calibration = parse_calibration(text)
    assert calibration.camera_name == '' and calibration.d == (1e-05, -3.0)
    assert calibration.distortion_model == 'fisheye_custom'


def test_the_shipped_example_is_a_valid_calibration():
    example = Path(__file__).resolve().parents[1] / 'config' / 'camera_info_example.yaml'
    calibration = load_calibration(example)
    assert (calibration.width, calibration.height) == (640, 480)
    assert len(calibration.d) == 5 and calibration.camera_matrix()[2, 2] == 1.0


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(CalibrationError, match=r'calibration file .*nope\.yaml does not exist'):
        load_calibration(tmp_path / 'nope.yaml')
    with pytest.raises(CalibrationError, match='is not a file'):
        load_calibration(tmp_path)


def test_not_yaml(tmp_path):
    path = tmp_path / 'broken.yaml'
    path.write_text('image_width: [640\nimage_height: 480\n')
    with pytest.raises(CalibrationError, match=r'broken\.yaml is not YAML \(line \d+'):
        load_calibration(path)
    path.write_bytes(b'\xff\xfe\x00binary')
    with pytest.raises(CalibrationError, match='cannot read'):
        load_calibration(path)


@pytest.mark.parametrize('text', ['', '- 1\n- 2\n', 'just a string\n'])
def test_not_a_mapping(text):
    with pytest.raises(CalibrationError, match='not a camera calibration: expected a mapping'):
        parse_calibration(text, 'cam.yaml')


def test_missing_keys_are_all_named():
    with pytest.raises(CalibrationError,
                       match=r'cam\.yaml: missing distortion_model, projection_matrix \('):
        parse_calibration(edited(distortion_model=None, projection_matrix=None), 'cam.yaml')


@pytest.mark.parametrize(('key', 'value', 'message'), [
    ('camera_matrix', {'rows': 3, 'cols': 4, 'data': [0.0] * 12},
     'camera_matrix must be 3x3, got 3x4'),
    ('projection_matrix', {'rows': 3, 'cols': 3, 'data': [0.0] * 9},
     'projection_matrix must be 3x4, got 3x3'),
    ('rectification_matrix', {'rows': 3, 'cols': 3, 'data': [1.0] * 8},
     'rectification_matrix is 3x3, so its data needs 9 numbers, got 8'),
    ('distortion_coefficients', {'rows': 1, 'cols': 4, 'data': [0.0] * 4},
     'distortion model plumb_bob takes 5 distortion_coefficients, got 4'),
    ('distortion_coefficients', {'rows': 5, 'cols': 1, 'data': [0.0] * 5},
     'distortion_coefficients must be 1xN, got 5x1'),
    ('camera_matrix', [1, 0, 0, 0, 1, 0, 0, 0, 1], 'camera_matrix must be a mapping of rows'),
    ('camera_matrix', {'rows': 3, 'cols': 3, 'data': [1, 0, 'x', 0, 1, 0, 0, 0, 1]},
     "camera_matrix holds 'x', not a finite number"),
    ('camera_matrix', {'rows': 3, 'cols': 3, 'data': [1, 0, float('nan'), 0, 1, 0, 0, 0, 1]},
     'camera_matrix holds nan, not a finite number'),
    ('image_width', 0, 'image_width must be a positive number of pixels, got 0'),
    ('image_height', 'tall', "image_height must be a positive number of pixels, got 'tall'"),
    ('distortion_model', '', 'distortion_model must be a name'),
])
def test_bad_values_are_named(key, value, message):
    with pytest.raises(CalibrationError, match=re.escape('cam.yaml: ' + message)):
        parse_calibration(edited(**{key: value}), 'cam.yaml')


def test_size_mismatch_says_both_sizes():
    calibration = parse_calibration(GOOD)
    message = size_mismatch(calibration, 640, 480)
    assert 'test_cam is for 96x64 images but the frames are 640x480' in message


def test_pinhole_is_the_uncalibrated_camera_info():
    k = np.array([[640.0, 0.0, 319.5], [0.0, 640.0, 239.5], [0.0, 0.0, 1.0]])
    pinhole = CameraCalibration.pinhole(k, 640, 480)
    assert pinhole.d == (0.0,) * 5 and pinhole.distortion_model == 'plumb_bob'
    assert pinhole.r == (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    assert pinhole.p == (640.0, 0.0, 319.5, 0.0, 0.0, 640.0, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0)


# ---------------------------------------------------------------------- camera_info_url
def test_empty_url_is_no_calibration():
    assert resolve_camera_info_url('') is None
    assert resolve_camera_info_url('  ') is None


def test_file_urls_and_plain_paths(tmp_path, monkeypatch):
    assert resolve_camera_info_url('file:///etc/cams/left.yaml') == Path('/etc/cams/left.yaml')
    assert resolve_camera_info_url('file:///tmp/my%20cam.yaml') == Path('/tmp/my cam.yaml')
    assert resolve_camera_info_url('file://localhost/a.yaml') == Path('/a.yaml')
    assert resolve_camera_info_url('/abs/cam.yaml') == Path('/abs/cam.yaml')
    assert resolve_camera_info_url('relative/cam.yaml') == Path('relative/cam.yaml')
    monkeypatch.setenv('HOME', str(tmp_path))
    assert resolve_camera_info_url('~/cam.yaml') == tmp_path / 'cam.yaml'
    with pytest.raises(CalibrationError, match='three slashes'):
        resolve_camera_info_url('file://cams/left.yaml')


def test_package_urls_resolve_in_the_prefixes(tmp_path):
    first, second = tmp_path / 'ws1', tmp_path / 'ws2'
    (second / 'share' / 'my_cams' / 'calib').mkdir(parents=True)
    (first / 'share' / 'other').mkdir(parents=True)
    prefixes = [str(first), str(second)]
    assert resolve_camera_info_url('package://my_cams/calib/left.yaml', prefixes) == \
        second / 'share' / 'my_cams' / 'calib' / 'left.yaml'
    with pytest.raises(CalibrationError, match='package missing_pkg is not in AMENT_PREFIX_PATH'):
        resolve_camera_info_url('package://missing_pkg/left.yaml', prefixes)
    with pytest.raises(CalibrationError, match='package://<package>/<path'):
        resolve_camera_info_url('package://my_cams', prefixes)


def test_package_url_of_the_installed_example():
    """AMENT_PREFIX_PATH of the built workspace: the example is installed with the package."""
    path = resolve_camera_info_url('package://fma_sim_camera/config/camera_info_example.yaml')
    assert path.is_file() and load_calibration(path).camera_name == 'example_webcam'


def test_unsupported_schemes_are_refused():
    with pytest.raises(CalibrationError, match='unsupported scheme http://'):
        resolve_camera_info_url('http://example.org/cam.yaml')


# ---------------------------------------------------------------------- per frame
def test_without_a_url_every_frame_gets_an_approximate_k():
    frames = FrameCalibration.from_url('')
    [event] = frames.start_events()
    assert event.level == 'warn' and 'no camera_info_url' in event.message
    calibration, events = frames.for_frame(96, 64)
    assert events == [] and (calibration.width, calibration.height) == (96, 64)
    assert calibration.k == (96.0, 0.0, 47.5, 0.0, 96.0, 31.5, 0.0, 0.0, 1.0)
    assert frames.for_frame(640, 480)[0].k[2] == 319.5  # each frame its own size
    assert frames.describe() == \
        'none (approximate K from the image size; set camera_info_url)'
    assert frames.note.startswith('uncalibrated') and frames.warning == ''


def test_a_calibration_goes_with_every_frame_and_a_size_change_is_warned_once(tmp_path):
    path = tmp_path / 'cam.yaml'
    path.write_text(GOOD)
    frames = FrameCalibration.from_url(f'file://{path}')
    [event] = frames.start_events()
    assert event.level == 'info' and f'test_cam (96x64, plumb_bob) from {path}' in event.message
    assert frames.for_frame(96, 64) == (parse_calibration(GOOD), [])
    assert frames.warning == '' and frames.note == ''
    calibration, events = frames.for_frame(128, 64)
    assert calibration.width == 96  # published as it is
    assert [e.level for e in events] == ['warn'] and '96x64 images' in events[0].message
    assert frames.for_frame(128, 64)[1] == []  # once per size
    assert 'the frames are 128x64' in frames.warning
    assert frames.describe() == f'{path} (test_cam, 96x64)'
    frames.for_frame(96, 64)
    assert frames.warning == ''


def test_a_bad_calibration_is_one_error_and_an_approximate_k(tmp_path):
    frames = FrameCalibration.from_url(str(tmp_path / 'missing.yaml'))
    [event] = frames.start_events()
    assert event.level == 'error' and 'does not exist' in event.message
    assert 'approximate K instead' in event.message
    assert frames.for_frame(96, 64)[0].k[0] == 96.0
    assert frames.warning.startswith('camera_info_url failed')
    assert frames.describe().startswith('none: camera calibration file')
    assert frames.note == ''
