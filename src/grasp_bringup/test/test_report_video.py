"""The report's video is H.264 (yuv420p, even size, index first) that browsers play, decoded
back here; VP9 in WebM without an H.264 encoder; no video, said plainly, without ffmpeg.

OpenCV's own writer made MPEG-4 Part 2 (``FMP4``), which neither browsers nor GitHub's viewer
play.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import imageio_ffmpeg
import numpy as np
import pytest

from grasp_bringup.reporting.video import (
    PREFERENCE,
    Encoder,
    VideoWriter,
    find_encoder,
    find_ffmpeg,
    write_video,
)

FRAMES = 12


def frames(width: int = 161, height: int = 121) -> list[np.ndarray]:
    """A bright square moving right on a dark background (odd size on purpose)."""
    out = []
    for i in range(FRAMES):
        rgb = np.full((height, width, 3), 30, np.uint8)
        rgb[40:80, 10 + 8 * i:50 + 8 * i] = (230, 60, 40)
        out.append(rgb)
    return out


def probe(path: Path) -> dict:
    """What ffmpeg (imageio-ffmpeg's binary) says the file holds."""
    reader = imageio_ffmpeg.read_frames(str(path))
    try:
        return next(reader)
    finally:
        reader.close()


def decoded(path: Path) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(path))
    try:
        assert capture.isOpened(), path
        out = []
        while True:
            ok, frame = capture.read()
            if not ok:
                return out
            out.append(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    finally:
        capture.release()


def atoms(path: Path) -> list[str]:
    """The top-level boxes of an MP4 file, in order."""
    data, names, offset = path.read_bytes(), [], 0
    while offset + 8 <= len(data):
        size = int.from_bytes(data[offset:offset + 4], 'big')
        names.append(data[offset + 4:offset + 8].decode('latin-1'))
        if size == 1:
            size = int.from_bytes(data[offset + 8:offset + 16], 'big')
        if size < 8:
            break
        offset += size
    return names


def test_the_ffmpeg_here_has_an_h264_encoder():
    encoder, found = find_encoder()
    assert encoder is not None, found
    assert (encoder.name, encoder.codec, encoder.suffix) == ('libx264', 'h264', '.mp4')


def test_the_video_is_h264_yuv420p_even_sized_with_its_index_first(tmp_path):
    encoder, _ = find_encoder()
    writer = write_video(tmp_path / 'debug', frames(), 30.0, encoder)
    assert writer.error == '' and writer.frames == FRAMES
    assert writer.path == tmp_path / 'debug.mp4'
    meta = probe(writer.path)
    assert meta['codec'] == 'h264'
    assert meta['pix_fmt'].startswith('yuv420p')
    assert tuple(meta['size']) == (162, 122)  # 161×121 padded to even
    assert meta['fps'] == pytest.approx(30.0)
    boxes = atoms(writer.path)
    assert boxes.index('moov') < boxes.index('mdat')  # +faststart
    count, _ = imageio_ffmpeg.count_frames_and_secs(str(writer.path))
    assert count == FRAMES
    pictures = decoded(writer.path)  # OpenCV's own decoder too
    assert len(pictures) == FRAMES
    assert pictures[5].shape == (122, 162, 3)
    original = frames()[5]
    assert np.abs(pictures[5][:121, :161].astype(int) - original).mean() < 4.0


def test_frames_of_another_size_are_scaled_to_the_first(tmp_path):
    encoder, _ = find_encoder()
    sizes = frames(160, 120)[:3] + frames(320, 240)[:3]
    writer = write_video(tmp_path / 'v', sizes, 10.0, encoder)
    assert writer.frames == 6 and not writer.error
    assert tuple(probe(writer.path)['size']) == (160, 120)


def test_without_h264_the_video_is_vp9_in_webm(tmp_path):
    name, codec, suffix, options = PREFERENCE[-1]
    encoder = Encoder(find_ffmpeg(), name, codec, suffix, options)
    writer = write_video(tmp_path / 'debug', frames(), 30.0, encoder)
    assert writer.path == tmp_path / 'debug.webm' and not writer.error
    assert probe(writer.path)['codec'] == 'vp9'
    assert len(decoded(writer.path)) == FRAMES


def fake_ffmpeg(tmp_path: Path, encoders: str) -> str:
    script = tmp_path / 'ffmpeg'
    script.write_text('#!/bin/sh\ncat <<EOF\nEncoders:\n V..... = Video\n ------\n'
                      f'{encoders}EOF\n')
    script.chmod(0o755)
    return str(script)


def test_the_best_encoder_of_an_ffmpeg_is_chosen(tmp_path):
    only_vp9 = fake_ffmpeg(tmp_path, ' V....D libvpx-vp9           libvpx VP9 (codec vp9)\n'
                                     ' A....D aac                  AAC\n')
    encoder, found = find_encoder(only_vp9)
    assert encoder is not None and encoder.name == 'libvpx-vp9' and found == 'vp9 (libvpx-vp9)'
    (tmp_path / 'other').mkdir()
    none = fake_ffmpeg(tmp_path / 'other', ' V....D mpeg4                MPEG-4 part 2\n')
    encoder, found = find_encoder(none)
    assert encoder is None
    assert 'none of the encoders libx264, libopenh264, libvpx-vp9' in found
    assert 'pip install imageio-ffmpeg' in found


def test_an_encoder_that_fails_leaves_no_file_and_says_why(tmp_path):
    broken = Encoder(str(tmp_path / 'no-ffmpeg-here'), 'libx264', 'h264', '.mp4', ())
    writer = VideoWriter(tmp_path / 'debug', 30.0, broken)
    for rgb in frames()[:3]:
        writer.write(rgb)
    assert writer.close() is False
    assert 'could not start' in writer.error
    assert not (tmp_path / 'debug.mp4').exists()
    encoder, _ = find_encoder()
    bad = Encoder(encoder.ffmpeg, 'libx264', 'h264', '.mp4', ('-crf', 'not-a-number'))
    writer = write_video(tmp_path / 'bad', frames()[:3], 30.0, bad)
    assert writer.error.startswith('libx264 failed (exit status')
    assert not writer.path.exists()
