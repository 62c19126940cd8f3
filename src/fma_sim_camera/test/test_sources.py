"""File and device sources: playback, looping, clear errors, recovery after a loss."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from fma_sim_camera.device_source import DeviceSource, RateMeter, parse_device
from fma_sim_camera.file_source import FileSource, SourceError

FRAMES = 8
SIZE = (96, 64)  # width, height


def frame_number(rgb: np.ndarray) -> int:
    """The test videos encode the frame number as the brightness of the green channel."""
    return round(float(rgb[..., 1].mean()) / 25.0)


def make_frame(i: int) -> np.ndarray:
    bgr = np.zeros((SIZE[1], SIZE[0], 3), np.uint8)
    bgr[..., 1] = 25 * i
    bgr[:10, :10, 2] = 255  # red corner: proves the channels come out RGB
    return bgr


def write_video(path: Path, frames: int = FRAMES) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*'MJPG'), 10.0, SIZE)
    assert writer.isOpened(), 'OpenCV cannot write MJPG here'
    for i in range(frames):
        writer.write(make_frame(i))
    writer.release()
    return path


@pytest.fixture
def video(tmp_path: Path) -> Path:
    return write_video(tmp_path / 'clip.avi')


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    directory = tmp_path / 'frames'
    directory.mkdir()
    for i in range(FRAMES):
        cv2.imwrite(str(directory / f'frame_{i:03d}.png'), make_frame(i))
    (directory / 'notes.txt').write_text('not an image')
    return directory


def test_video_plays_in_order_and_loops(video):
    source = FileSource(video, loop=True)
    assert not source.is_folder and source.nominal_rate == pytest.approx(10.0)
    numbers = []
    for _ in range(FRAMES + 3):
        frame = source.next_frame()
        assert frame.shape == (SIZE[1], SIZE[0], 3)
        assert frame[2, 2, 0] > 200 and frame[2, 2, 2] < 50  # RGB, not BGR
        numbers.append(frame_number(frame))
    assert numbers == [*range(FRAMES), 0, 1, 2]
    assert source.loops == 1
    source.close()


def test_video_without_loop_ends(video):
    source = FileSource(video, loop=False)
    frames = [source.next_frame() for _ in range(FRAMES)]
    assert all(f is not None for f in frames)
    assert source.next_frame() is None
    assert source.next_frame() is None


def test_image_folder_plays_in_name_order_and_skips_broken_files(folder):
    (folder / 'frame_004.png').write_bytes(b'not a png')
    source = FileSource(folder, loop=False)
    assert source.is_folder
    numbers = []
    while (frame := source.next_frame()) is not None:
        numbers.append(frame_number(frame))
    assert numbers == [0, 1, 2, 3, 5, 6, 7]
    assert source.skipped == [str(folder / 'frame_004.png')]
    looping = FileSource(folder, loop=True)
    assert [frame_number(looping.next_frame()) for _ in range(9)] == [0, 1, 2, 3, 5, 6, 7, 0, 1]


def test_file_errors_are_clear(tmp_path):
    with pytest.raises(SourceError, match='does not exist'):
        FileSource(tmp_path / 'missing.avi')
    with pytest.raises(SourceError, match='no file given'):
        FileSource('')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(SourceError, match='holds no png/jpg'):
        FileSource(tmp_path / 'empty')
    junk = tmp_path / 'junk.avi'
    junk.write_bytes(b'\x00garbage' * 100)
    with pytest.raises(SourceError, match='cannot decode'):
        FileSource(junk)


class ManualClock:
    """A clock the test moves by hand, so back-off delays are checked without sleeping."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_missing_device_reports_once_and_backs_off():
    clock = ManualClock()
    device = DeviceSource('/dev/video93', retry_initial=0.5, retry_max=2.0, clock=clock)
    frame, events = device.poll()
    assert frame is None
    assert [e.level for e in events] == ['error']
    assert 'video device /dev/video93 does not exist' in events[0].message
    assert 'retrying in 0.5 s' in events[0].message
    assert device.poll() == (None, [])  # not due yet: nothing tried
    delays, levels = [], []
    for _ in range(5):
        clock.now += device.seconds_until_retry()
        _, events = device.poll()
        levels += [e.level for e in events]
        delays.append(device.seconds_until_retry())
    assert delays == [1.0, 2.0, 2.0, 2.0, 2.0]  # doubling, capped at retry_max
    assert 'error' not in levels and levels.count('warn') == 1  # one reminder, then quiet
    assert device.attempts == 6 and not device.is_open


def test_unopenable_device_index_is_an_error_not_a_crash():
    device = DeviceSource('37', retry_initial=0.1)
    assert device.device == 37
    frame, events = device.poll()
    assert frame is None and events[0].level == 'error'
    assert 'cannot open index 37' in events[0].message


def test_device_recovers_after_it_stops_delivering(tmp_path):
    """A video file opened as a device ends like an unplugged camera, then comes back."""
    clip = write_video(tmp_path / 'camera.avi', frames=4)
    clock = ManualClock()
    device = DeviceSource(str(clip), width=SIZE[0], height=SIZE[1], retry_initial=0.25,
                          clock=clock)
    received, messages, rates = [], [], []
    for _ in range(14):
        frame, events = device.poll()
        messages += [(e.level, e.message) for e in events]
        if frame is not None:
            received.append(frame_number(frame))
            rates.append(device.rate.rate(clock.now))
            clock.now += 0.1
        else:
            clock.now += device.seconds_until_retry()
    assert received[:4] == [0, 1, 2, 3] and received[4:8] == [0, 1, 2, 3]
    assert device.losses >= 2
    lost = [m for level, m in messages if 'stopped delivering' in m]
    assert lost and all('retrying in 0.2 s' in m or 'retrying in 0.5 s' in m for m in lost)
    assert any(level == 'info' and 'opened' in m and 'again' in m for level, m in messages)
    assert max(rates) == pytest.approx(10.0)  # the rate it really delivered: 1 per 0.1 s
    device.close()


def test_rate_meter():
    meter = RateMeter(window=1.0)
    for i in range(31):
        meter.tick(10.0 + i / 30.0)
    assert meter.rate() == pytest.approx(30.0)
    assert meter.rate(now=20.0) == 0.0  # nothing recent


def test_parse_device():
    assert parse_device('0') == 0
    assert parse_device(' 2 ') == 2
    assert parse_device('/dev/video0') == '/dev/video0'
    with pytest.raises(ValueError, match='empty'):
        DeviceSource(' ')
    with pytest.raises(ValueError, match='4 characters'):
        DeviceSource('/dev/video0', fourcc='MJPEG')
