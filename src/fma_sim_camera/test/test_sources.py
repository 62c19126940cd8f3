"""File and device sources: playback, looping, clear errors, recovery after a loss."""

from __future__ import annotations

from pathlib import Path
import threading

import cv2
import numpy as np
import pytest

from fma_sim_camera.capture_thread import CaptureThread
from fma_sim_camera.device_source import DeviceSource, RateMeter, parse_device
from fma_sim_camera.file_source import FileSource, SourceError
from fma_sim_camera.frame_source import SourceEvent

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


def test_rate_meter_on_a_clock_that_pauses_and_jumps_back():
    """The camera measures on its ROS clock: a paused replay keeps the last rate, a replay
    started again measures afresh instead of reporting 0 fps for the length of the jump."""
    meter = RateMeter(window=1.0)
    for i in range(31):
        meter.tick(100.0 + i / 30.0)
    assert meter.rate(now=101.0) == pytest.approx(30.0)  # paused at 101 s: still 30 fps
    for i in range(16):
        meter.tick(5.0 + i / 15.0)  # started again at 5 s, now at 15 fps
    assert meter.rate(now=6.0) == pytest.approx(15.0)
    assert meter.rate(now=2.0) == 0.0  # back again, nothing since


def test_parse_device():
    assert parse_device('0') == 0
    assert parse_device(' 2 ') == 2
    assert parse_device('/dev/video0') == '/dev/video0'
    with pytest.raises(ValueError, match='empty'):
        DeviceSource(' ')
    with pytest.raises(ValueError, match='4 characters'):
        DeviceSource('/dev/video0', fourcc='MJPEG')


def test_capture_thread_delivers_and_survives_an_unexpected_error():
    script = [(1, []), RuntimeError('driver fault'), (None, [SourceEvent('info', 'x')]),
              (2, []), (3, [])]
    delivered, events, calls = [], [], []
    done = threading.Event()

    def poll():
        step = script.pop(0) if script else (None, [])
        if isinstance(step, Exception):
            raise step
        return step

    def deliver(frame):
        delivered.append(frame)
        if frame == 3:
            done.set()

    thread = CaptureThread('cam', poll, idle=lambda: 0.0,
                           recover=lambda: calls.append('recover') or 0.01,
                           release=lambda: calls.append('release'), deliver=deliver,
                           report=events.append)
    thread.start()
    assert done.wait(5.0)
    assert thread.stop() and not thread.running
    assert delivered == [1, 2, 3]
    assert [e.level for e in events] == ['error', 'info']
    assert events[0].message == "cam: unexpected capture error: RuntimeError('driver fault')"
    assert calls == ['recover', 'release']  # released after the error and at the end


def test_device_source_delivers_frames_from_its_capture_thread(tmp_path):
    clip = write_video(tmp_path / 'camera.avi', frames=4)
    device = DeviceSource(str(clip), width=SIZE[0], height=SIZE[1], retry_initial=0.05)
    frames, events = [], []
    enough = threading.Event()

    def deliver(frame):
        frames.append(frame)
        if len(frames) >= 6:
            enough.set()

    assert not device.paced and device.kind == 'device'
    device.start(deliver, events.append)
    try:
        assert enough.wait(10.0), f'{len(frames)} frames, events {events}'
    finally:
        device.close()
    assert [frame_number(f.image) for f in frames[:6]] == [0, 1, 2, 3, 0, 1]  # reopened
    first = frames[0]
    assert first.stamp is None and not first.truth
    assert (first.calibration.width, first.calibration.height) == SIZE
    assert first.calibration.k == (96.0, 0.0, 47.5, 0.0, 96.0, 31.5, 0.0, 0.0, 1.0)
    assert any(e.level == 'error' and 'stopped delivering' in e.message for e in events)
    assert events[0].level == 'warn' and 'no camera_info_url' in events[0].message
    status = device.status()
    assert status.values['device'] == str(clip) and status.values['frame_size'] == '96x64'
    assert status.values['calibration'].startswith('none (approximate K')
    assert status.note.startswith('uncalibrated')
    assert not device.is_open  # closed with the thread


def test_file_source_ticks_frames_and_ends_once(folder):
    source = FileSource(folder, loop=False, framerate=12.5)
    frames, events = [], []
    assert source.paced and source.kind == 'file'
    source.start(frames.append, events.append)
    for _ in range(FRAMES + 3):
        source.tick()
    assert [frame_number(f.image) for f in frames] == list(range(FRAMES))
    assert [e.message for e in events[1:]] == [
        f'playing image folder {folder} at 12.5 fps',
        f'end of {folder} (loop is off): no more frames']
    assert source.ended and source.status().ended == 'end of file'
    source.set_loop(True)  # starts again
    source.tick()
    assert frame_number(frames[-1].image) == 0 and not source.status().ended
