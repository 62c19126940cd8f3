"""Images of every encoding users record go through grasp_bags and track_bag; bad ones are
skipped with a count.

sensor_msgs/Image rgb8, bgr8, mono8, mono16, bayer_* and CompressedImage jpeg, png, written
to bags here, decoded back to the scene's colours, and tracked by track_bag (its ``main``,
in-process: the same code as the installed command, without an interpreter start per case).
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import cv2
from geometry_msgs.msg import PolygonStamped
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CompressedImage, Image

from grasp_bags.reader import BagReader
from grasp_bags.writer import BagWriter
from grasp_vision_snakes import track_bag
from grasp_vision_snakes.image_codec import compressed_to_rgb, image_to_rgb

WIDTH, HEIGHT, FRAMES = 200, 150, 8
DISC, BLOCK, BACKGROUND = (40, 190, 70), (40, 60, 220), 40
ENCODINGS = ['rgb8', 'bgr8', 'mono8', 'mono16', 'bayer_rggb8', 'bayer_bggr8', 'bayer_gbrg8',
             'bayer_grbg8', 'jpeg', 'png']


def scene(index: int) -> np.ndarray:
    """RGB: a green disc moving right towards a fixed blue block."""
    image = np.full((HEIGHT, WIDTH, 3), BACKGROUND, np.uint8)
    cv2.rectangle(image, (140, 40), (180, 110), BLOCK, -1)
    cx = 80 + 2.75 * index
    cv2.circle(image, (int(cx * 16), 75 * 16), 30 * 16, DISC, -1, cv2.LINE_AA, shift=4)
    return image


def mosaic(rgb: np.ndarray, pattern: str) -> np.ndarray:
    """A Bayer sensor's raw image: ``pattern`` names the 2×2 cell row by row (ROS names)."""
    raw = np.zeros(rgb.shape[:2], np.uint8)
    for (dy, dx), colour in zip([(0, 0), (0, 1), (1, 0), (1, 1)], pattern, strict=True):
        raw[dy::2, dx::2] = rgb[dy::2, dx::2, 'rgb'.index(colour)]
    return raw


def message(index: int, encoding: str):
    rgb = scene(index)
    if encoding in ('jpeg', 'png'):
        ok, data = cv2.imencode('.jpg' if encoding == 'jpeg' else '.png',
                                cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        assert ok
        msg = CompressedImage(format=f'rgb8; {encoding} compressed bgr8', data=data.tobytes())
    else:
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        pixels = {
            'rgb8': rgb, 'bgr8': rgb[:, :, ::-1], 'mono8': gray,
            'mono16': gray.astype(np.uint16) * 257,
        }.get(encoding)
        if pixels is None:
            pixels = mosaic(rgb, encoding[len('bayer_'):len('bayer_') + 4])
        pixels = np.ascontiguousarray(pixels)
        msg = Image(height=HEIGHT, width=WIDTH, encoding=encoding,
                    step=pixels.strides[0], data=pixels.tobytes())
    msg.header.stamp.sec = 100 + index
    msg.header.frame_id = 'camera_optical_frame'
    return msg


def msgtype(encoding: str) -> str:
    compressed = encoding in ('jpeg', 'png')
    return f'sensor_msgs/msg/{"CompressedImage" if compressed else "Image"}'


def write_bag(path: Path, encoding: str, frames: int = FRAMES, damage=None) -> Path:
    with BagWriter(path) as bag:
        for index in range(frames):
            data = serialize_message(message(index, encoding))
            if damage is not None:
                data = damage(index, data)
            bag.write('/camera/image_raw', msgtype(encoding), (100 + index) * 10**9, data)
    return path


def run_track_bag(*args) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = track_bag.main([str(a) for a in args] + ['--quiet'])
    return status, out.getvalue(), err.getvalue()


@pytest.fixture
def init_file(tmp_path) -> Path:
    path = tmp_path / 'init.yaml'
    path.write_text('objects:\n'
                    '  disc: {polygon: [[80, 55], [60, 75], [80, 95], [100, 75]]}\n'
                    '  block: {polygon: [[145, 45], [145, 105], [175, 105], [175, 45]]}\n')
    return path


def disc_error(out: Path, index: int) -> float:
    """Mean distance (px) of the disc's snake from the true circle in frame ``index``."""
    snakes = [deserialize_message(m.data, PolygonStamped)
              for m in BagReader(out).messages(['/snakes/disc'])]
    stamp = 100 + index
    (snake,) = [s for s in snakes if s.header.stamp.sec == stamp]
    points = np.array([(p.x, p.y) for p in snake.polygon.points])
    return float(np.abs(np.hypot(points[:, 0] - (80 + 2.75 * index), points[:, 1] - 75)
                        - 30).mean())


@pytest.mark.parametrize('encoding', ENCODINGS)
def test_every_encoding_decodes_to_the_scene_and_is_tracked(tmp_path, init_file, encoding):
    bag = write_bag(tmp_path / 'bag', encoding)
    (raw,) = list(BagReader(bag).messages())[:1]
    if encoding in ('jpeg', 'png'):
        decoded = compressed_to_rgb(deserialize_message(raw.data, CompressedImage).format,
                                    deserialize_message(raw.data, CompressedImage).data)
    else:
        image = deserialize_message(raw.data, Image)
        decoded = image_to_rgb(image.encoding, image.width, image.height, image.step,
                               bytes(image.data), image.is_bigendian)
    truth = scene(0)
    if encoding.startswith('mono'):
        truth = cv2.cvtColor(cv2.cvtColor(truth, cv2.COLOR_RGB2GRAY), cv2.COLOR_GRAY2RGB)
    tolerance = 12 if encoding == 'jpeg' else 1
    for x, y in ((80, 75), (160, 75), (20, 20)):  # disc, block, background
        assert np.abs(decoded[y, x].astype(int) - truth[y, x]).max() <= tolerance, (x, y)
    out = tmp_path / 'out'
    status, stdout, stderr = run_track_bag(bag, '--init', init_file, '-o', out)
    assert status == 0, stderr
    assert f'{FRAMES} frames of /camera/image_raw' in stdout and ', 0 skipped' in stdout
    assert disc_error(out, FRAMES - 1) < 1.5


@pytest.mark.parametrize('encoding', ['bgr8', 'bayer_grbg8', 'jpeg'])
def test_colour_encodings_initialise_from_colour(tmp_path, encoding):
    params = tmp_path / 'tracker.yaml'
    params.write_text('snake_tracker:\n  ros__parameters:\n    objects: [disc]\n'
                      '    disc: {color_range: [50, 100, 60, 80, 255, 255]}\n')
    out = tmp_path / 'out'
    status, _, stderr = run_track_bag(write_bag(tmp_path / 'bag', encoding), '--params',
                                      params, '-o', out)
    assert status == 0, stderr
    assert disc_error(out, FRAMES - 1) < 1.5


def _short_data(index: int, data: bytes) -> bytes:
    """Frame 3 claims 200×150 but carries half the pixels (re-serialised consistently)."""
    if index != 3:
        return data
    image = deserialize_message(data, Image)
    image.data = bytes(image.data)[: len(image.data) // 2]
    return serialize_message(image)


def _bad_pixels(index: int, data: bytes) -> bytes:
    if index == 2:
        image = deserialize_message(data, Image)
        image.encoding = 'yuv422_yuy2_10bit'
        return serialize_message(image)
    return _short_data(index, data)


def test_images_whose_data_does_not_fit_are_skipped_and_counted(tmp_path, init_file):
    bag = write_bag(tmp_path / 'bag', 'rgb8', damage=_bad_pixels)
    out = tmp_path / 'out'
    status, stdout, stderr = run_track_bag(bag, '--init', init_file, '-o', out)
    assert status == 0, stderr
    assert f'{FRAMES - 2} frames of /camera/image_raw' in stdout and '2 skipped' in stdout
    assert 'needs 90000 bytes' in stderr and 'yuv422_yuy2_10bit' in stderr
    stamps = [deserialize_message(m.data, PolygonStamped).header.stamp.sec
              for m in BagReader(out).messages(['/snakes/disc'])]
    assert stamps == [100 + i for i in range(FRAMES) if i not in (2, 3)]
    assert disc_error(out, FRAMES - 1) < 1.5


def test_compressed_images_that_do_not_decode_are_skipped(tmp_path, init_file):
    def garbage(index: int, data: bytes) -> bytes:
        if index != 1:
            return data
        image = deserialize_message(data, CompressedImage)
        image.data = b'\xff\xd8\xff' + bytes(500)  # a JPEG header, then nothing
        return serialize_message(image)

    out = tmp_path / 'out'
    status, stdout, stderr = run_track_bag(write_bag(tmp_path / 'bag', 'jpeg', damage=garbage),
                                           '--init', init_file, '-o', out)
    assert status == 0, stderr
    assert f'{FRAMES - 1} frames' in stdout and '1 skipped' in stdout
    assert 'could not decode' in stderr and '503 bytes' in stderr


def test_a_message_that_does_not_decode_is_skipped_by_track_bag(tmp_path, init_file):
    bag = write_bag(tmp_path / 'bag', 'rgb8',
                    damage=lambda index, data: data[:40] if index == 2 else data)
    out = tmp_path / 'out'
    status, stdout, _ = run_track_bag(bag, '--init', init_file, '-o', out)
    assert status == 0 and f'{FRAMES - 1} frames' in stdout and '1 skipped' in stdout
