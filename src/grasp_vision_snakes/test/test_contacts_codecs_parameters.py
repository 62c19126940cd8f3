"""Pure helpers of the nodes: contact synchronisation, image codecs, the parameter table."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from grasp_vision_snakes.algorithm.contacts import ContactMonitor, parse_pairs
from grasp_vision_snakes.algorithm.tracker import TrackerParameters
from grasp_vision_snakes.image_codec import ImageDecodeError, compressed_to_rgb, image_to_rgb
from grasp_vision_snakes.parameters import SPECS, object_spec, parameter_values, tracker_parameters

SQUARE = np.array([[0, 0], [0, 10], [10, 10], [10, 0]], float)


def shifted(dx: float) -> np.ndarray:
    return SQUARE + np.array([dx, 0.0])


def test_pairs_default_to_all_and_are_checked():
    assert parse_pairs([], ['a', 'b', 'c']) == [('a', 'b'), ('a', 'c'), ('b', 'c')]
    assert parse_pairs(['c|a'], ['a', 'b', 'c']) == [('c', 'a')]
    for bad in ('a', 'a|a', 'a|x', 'a|b|c'):
        with pytest.raises(ValueError):
            parse_pairs([bad], ['a', 'b', 'c'])


def test_frames_are_emitted_once_complete_and_never_mixed():
    monitor = ContactMonitor([('a', 'b')])
    assert monitor.add('a', 1, shifted(0)) == []
    assert monitor.add('a', 2, shifted(0)) == []  # b has not sent frame 1 yet
    frames = monitor.add('b', 1, shifted(15))
    assert [(f.stamp_ns, f.contacts[0].distance) for f in frames] == [(1, 5.0)]
    frames = monitor.add('b', 2, shifted(12))
    assert frames[0].contacts[0].distance == pytest.approx(2.0)
    assert frames[0].contacts[0].rate == pytest.approx(-3.0e9)  # px/s over 1 ns


def test_a_lost_object_does_not_hold_frames_back():
    monitor = ContactMonitor([('a', 'b'), ('a', 'c')])
    monitor.add('a', 10, shifted(0))
    monitor.add('b', 10, shifted(20))
    # c published nothing for frame 10 (lost) but moves on to frame 11:
    frames = monitor.add('c', 11, shifted(30))
    assert [f.stamp_ns for f in frames] == [10]
    assert [c.pair for c in frames[0].contacts] == ['a|b']


def test_add_frame_measures_every_pair_present():
    monitor = ContactMonitor(parse_pairs([], ['a', 'b', 'c']))
    frame = monitor.add_frame(5, {'a': shifted(0), 'b': shifted(5)})[0]
    assert [(c.pair, c.distance) for c in frame.contacts] == [('a|b', 0.0)]


def _pattern() -> np.ndarray:
    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[..., 0] = np.arange(6) * 40
    rgb[..., 1] = 100
    rgb[..., 2] = np.arange(4)[:, None] * 60
    return rgb


def test_image_encodings_round_trip():
    rgb = _pattern()
    assert np.array_equal(image_to_rgb('rgb8', 6, 4, 18, rgb.tobytes()), rgb)
    bgr = rgb[..., ::-1].copy()
    assert np.array_equal(image_to_rgb('bgr8', 6, 4, 18, bgr.tobytes()), rgb)
    padded = np.zeros((4, 20), np.uint8)
    padded[:, :18] = rgb.reshape(4, 18)
    assert np.array_equal(image_to_rgb('rgb8', 6, 4, 20, padded.tobytes()), rgb)
    grey = np.arange(24, dtype=np.uint8).reshape(4, 6)
    assert np.array_equal(image_to_rgb('mono8', 6, 4, 6, grey.tobytes())[..., 1], grey)
    deep = (grey.astype(np.uint16) << 8) | 0x7F
    assert np.array_equal(image_to_rgb('mono16', 6, 4, 12, deep.tobytes())[..., 0], grey)
    assert np.array_equal(
        image_to_rgb('mono16', 6, 4, 12, deep.byteswap().tobytes(), is_bigendian=1)[..., 0], grey)
    bayer = np.full((4, 6), 128, np.uint8)
    assert image_to_rgb('bayer_rggb8', 6, 4, 6, bayer.tobytes()).shape == (4, 6, 3)


def test_bad_images_are_refused_with_the_reason():
    with pytest.raises(ImageDecodeError, match='unsupported image encoding'):
        image_to_rgb('32FC1', 6, 4, 24, bytes(96))
    with pytest.raises(ImageDecodeError, match='needs 72 bytes'):
        image_to_rgb('rgb8', 6, 4, 18, bytes(10))
    with pytest.raises(ImageDecodeError, match='step'):
        image_to_rgb('rgb8', 6, 4, 6, bytes(72))
    with pytest.raises(ImageDecodeError, match='no data'):
        image_to_rgb('rgb8', 0, 4, 0, b'')
    with pytest.raises(ImageDecodeError, match='could not decode'):
        compressed_to_rgb('jpeg', b'not a jpeg')
    with pytest.raises(ImageDecodeError, match='unsupported compressed'):
        compressed_to_rgb('tiff', b'')


@pytest.mark.parametrize('extension', ['.png', '.jpg'])
def test_compressed_images_decode_to_rgb(extension):
    rgb = np.zeros((16, 16, 3), np.uint8)
    rgb[..., 0] = 200  # red
    ok, data = cv2.imencode(extension, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok
    decoded = compressed_to_rgb('rgb8; jpeg compressed bgr8' if extension == '.jpg' else 'png',
                                data.tobytes())
    assert decoded.shape == (16, 16, 3)
    assert abs(int(decoded[8, 8, 0]) - 200) <= 3 and decoded[8, 8, 2] <= 3


def test_parameter_table_matches_the_dataclasses_both_ways():
    defaults = parameter_values(TrackerParameters())
    assert tracker_parameters(defaults) == TrackerParameters()
    assert len(defaults) == len(SPECS)
    changed = tracker_parameters({'gamma': 2, 'loss.min_area_px': 10.0, 'resample': False})
    assert changed.greedy.gamma == 2.0 and isinstance(changed.greedy.gamma, float)
    assert changed.loss.min_area_px == 10.0 and changed.resample is False


def test_parameter_problems_are_all_reported():
    with pytest.raises(ValueError) as raised:
        tracker_parameters({'window': 4, 'alpha': -1.0, 'delta': 'much', 'speed': 3,
                            'max_iterations': 2.5, 'gamma': float('nan')})
    message = str(raised.value)
    for part in ('window must be odd', 'alpha must be at least', 'delta must be a number',
                 "unknown tracker parameter 'speed'", 'max_iterations must be an integer',
                 'gamma must not be NaN'):
        assert part in message
    with pytest.raises(ValueError, match='max_segment_px'):
        tracker_parameters({'min_segment_px': 8.0, 'max_segment_px': 10.0})
    with pytest.raises(ValueError, match='outline_max_sagitta_px'):
        tracker_parameters({'outline_max_sagitta_px': 0.001})  # would add points by thousands
    assert tracker_parameters({'outline_max_sagitta_px': 0}).outline_max_sagitta_px == 0


def test_object_specs_from_parameters():
    spec = object_spec('bolt', [10, 10, 10, 40, 40, 40, 40, 10], [170, 90, 60, 10, 255, 255])
    assert spec.polygon.shape == (4, 2)
    assert spec.colour.lower == (170, 90, 60) and spec.colour.upper == (10, 255, 255)
    assert object_spec('bolt', [], [20, 90, 60, 30, 255, 255]).polygon is None
    for polygon, colour, part in (
        (None, None, 'needs bolt.polygon'),
        ([1, 2, 3], None, 'even count'),
        (None, [0, 0, 0, 300, 255, 255], '[0, 179]'),
        (None, [0, 0], '6 numbers'),
    ):
        with pytest.raises(ValueError, match=part):
            object_spec('bolt', polygon, colour)
    with pytest.raises(ValueError, match='name'):
        object_spec('a|b', None, [0, 0, 0, 10, 255, 255])


def test_the_object_model_follows_what_is_given_unless_chosen():
    square = [10, 10, 10, 40, 40, 40, 40, 10]
    red = [170, 90, 60, 10, 255, 255]
    assert object_spec('bolt', square).model_kind == 'histogram'  # a real object, by outline
    assert object_spec('bolt', None, red).model_kind == 'hsv_box'  # the paper's: a colour
    assert object_spec('bolt', square, red).model_kind == 'hsv_box'
    assert object_spec('bolt', square, red, 'histogram').model_kind == 'histogram'
    assert object_spec('bolt', square, None, 'hsv_box').model_kind == 'hsv_box'
    assert object_spec('bolt', square, None, '').model_kind == 'histogram'  # empty: not given
    with pytest.raises(ValueError, match=r'bolt\.appearance must be one of auto, hsv_box'):
        object_spec('bolt', square, None, 'histogramm')


def test_every_parameter_is_documented_in_the_readme_and_the_config():
    from pathlib import Path

    package = Path(__file__).resolve().parents[1]
    readme = (package / 'README.md').read_text()
    config = (package / 'config' / 'snake_tracker.yaml').read_text()
    for spec in SPECS:
        assert f'`{spec.name}`' in readme, spec.name
        assert spec.name.split('.')[-1] + ':' in config, spec.name


def test_a_snake_shrunk_inside_its_object_is_reported_degraded():
    from grasp_testing.synthetic_images import disc_outline, draw_disc
    from grasp_vision_snakes.algorithm.colour_model import HsvRange
    from grasp_vision_snakes.algorithm.tracker import (
        ObjectSpec,
        SnakeTracker,
        TrackLevel,
        with_greedy,
    )

    # A darker ring inside the disc (same hue: same object) is an interior edge that a snake
    # without its balloon settles on, as scikit-image's does on real footage.
    frame, _ = draw_disc((120, 90), 60, (40, 180, 60), size=(240, 180))
    cv2.circle(frame, (120, 90), 26, (30, 120, 40), -1, cv2.LINE_AA)
    params = with_greedy(TrackerParameters(motion_prediction=False), delta=0.0)
    inside = SnakeTracker([ObjectSpec('disc', polygon=disc_outline((120, 90), 26, 16),
                                      colour=HsvRange.from_list([50, 90, 60, 70, 255, 255]))],
                          params)
    result = inside.process(frame)[0]
    assert result.level == TrackLevel.WARN and 'edge' in result.message
    assert result.edge_fraction < 0.5
    on_it = SnakeTracker([ObjectSpec('disc', polygon=disc_outline((120, 90), 50, 40),
                                     colour=HsvRange.from_list([50, 90, 60, 70, 255, 255]))])
    for _ in range(4):
        result = on_it.process(frame)[0]
    assert result.level == TrackLevel.OK and result.edge_fraction > 0.9
