"""The report's video in a codec that browsers and GitHub's viewer play (no ROS here).

OpenCV's own MP4 writer makes MPEG-4 Part 2 (``mp4v``, FourCC ``FMP4``), which neither
browsers nor GitHub play. The frames therefore go to ffmpeg (the static binary that the
``imageio-ffmpeg`` wheel ships, else an ``ffmpeg`` on ``PATH``) and come out as H.264 in MP4
(libx264, else OpenH264): ``yuv420p`` (4:2:0, what every player decodes; it needs even
dimensions, so odd frames get one more row or column), with ``+faststart`` (the index before
the frames, so a browser plays while it loads). An ffmpeg without H.264 writes VP9 in WebM;
without ffmpeg there is no video, and :func:`find_encoder` says why.
"""

from __future__ import annotations

from collections.abc import Sequence
import contextlib
from dataclasses import dataclass
import functools
from pathlib import Path
import shutil
import subprocess
import tempfile

import cv2
import numpy as np

FASTSTART = ('-movflags', '+faststart')


@dataclass(frozen=True)
class Encoder:
    """An ffmpeg binary and the encoder of it to use."""

    ffmpeg: str
    name: str  # ffmpeg's encoder name (libx264, libopenh264, libvpx-vp9)
    codec: str  # what the file then holds (h264, vp9)
    suffix: str  # .mp4 or .webm
    options: tuple[str, ...]


# Best first. libx264 "veryfast" at CRF 23: a debug video of a minute at 640×480 takes a
# few seconds on one core and a few MB.
PREFERENCE: tuple[tuple[str, str, str, tuple[str, ...]], ...] = (
    ('libx264', 'h264', '.mp4', ('-preset', 'veryfast', '-crf', '23', *FASTSTART)),
    ('libopenh264', 'h264', '.mp4', ('-b:v', '2M', *FASTSTART)),
    ('libvpx-vp9', 'vp9', '.webm', ('-b:v', '0', '-crf', '35', '-deadline', 'realtime',
                                    '-cpu-used', '8')),
)
INSTALL_HINT = ('pip install imageio-ffmpeg (requirements.txt), or install ffmpeg '
                '(apt: ffmpeg)')


def find_ffmpeg() -> str | None:
    """imageio-ffmpeg's binary (or the one ``IMAGEIO_FFMPEG_EXE`` names), else ``ffmpeg``
    on ``PATH``; None when neither is there."""
    try:
        import imageio_ffmpeg

        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except (ImportError, RuntimeError):
        return shutil.which('ffmpeg')


@functools.lru_cache(maxsize=8)
def encoders_of(ffmpeg: str) -> frozenset[str]:
    """The encoder names ``ffmpeg -encoders`` lists (empty if it does not run)."""
    try:
        listed = subprocess.run([ffmpeg, '-hide_banner', '-encoders'], capture_output=True,
                                text=True, timeout=30, check=False).stdout
    except (OSError, subprocess.SubprocessError):
        return frozenset()
    names = set()
    for line in listed.splitlines():
        parts = line.split()
        if len(parts) >= 2 and len(parts[0]) == 6 and parts[0][0] == 'V':
            names.add(parts[1])
    return frozenset(names)


def find_encoder(ffmpeg: str | None = None) -> tuple[Encoder | None, str]:
    """The best encoder there is, and a sentence on what was found (for the report)."""
    ffmpeg = ffmpeg or find_ffmpeg()
    if ffmpeg is None:
        return None, f'no ffmpeg found: {INSTALL_HINT}'
    available = encoders_of(ffmpeg)
    for name, codec, suffix, options in PREFERENCE:
        if name in available:
            return Encoder(ffmpeg, name, codec, suffix, options), f'{codec} ({name})'
    return None, (f'{ffmpeg} has none of the encoders {", ".join(p[0] for p in PREFERENCE)}: '
                  f'{INSTALL_HINT}')


def even_size(width: int, height: int) -> tuple[int, int]:
    """The frame size 4:2:0 video can hold: each side rounded up to an even number."""
    return width + width % 2, height + height % 2


class VideoWriter:
    """RGB frames piped to ffmpeg; the size of the first frame is the video's.

    :attr:`path` is ``stem`` with the encoder's suffix (``debug`` → ``debug.mp4``). A frame of
    another size is scaled to the first one's. :meth:`close` says whether a video was written;
    :attr:`error` says why not (the file is then removed).
    """

    def __init__(self, stem: Path, fps: float, encoder: Encoder) -> None:
        self.encoder = encoder
        self.path = Path(stem).with_suffix(encoder.suffix)
        self.fps = fps
        self.frames = 0
        self.error = ''
        self._first: tuple[int, int] | None = None  # the first frame's width, height
        self._size: tuple[int, int] | None = None  # the video's
        self._process: subprocess.Popen | None = None
        self._broken = False
        self._log = tempfile.TemporaryFile()  # noqa: SIM115  closed in close()

    def _start(self, width: int, height: int) -> None:
        self._first = (width, height)
        self._size = even_size(width, height)
        command = [self.encoder.ffmpeg, '-hide_banner', '-loglevel', 'error', '-y',
                   '-f', 'rawvideo', '-pix_fmt', 'rgb24', '-s', f'{self._size[0]}x{self._size[1]}',
                   '-framerate', f'{self.fps:g}', '-i', '-', '-an', '-c:v', self.encoder.name,
                   '-pix_fmt', 'yuv420p', *self.encoder.options, str(self.path)]
        try:
            self._process = subprocess.Popen(command, stdin=subprocess.PIPE,
                                             stdout=subprocess.DEVNULL, stderr=self._log)
        except OSError as error:
            self.error = f'could not start {self.encoder.ffmpeg}: {error}'

    def _fit(self, rgb: np.ndarray) -> np.ndarray:
        assert self._first is not None and self._size is not None
        if (rgb.shape[1], rgb.shape[0]) != self._first:
            rgb = cv2.resize(rgb, self._first, interpolation=cv2.INTER_AREA)
        pad_x, pad_y = self._size[0] - self._first[0], self._size[1] - self._first[1]
        if pad_x or pad_y:  # an odd side: repeat the last row or column
            rgb = np.pad(rgb, ((0, pad_y), (0, pad_x), (0, 0)), mode='edge')
        return np.ascontiguousarray(rgb, dtype=np.uint8)

    def write(self, rgb: np.ndarray) -> None:
        if self.error or self._broken:
            return
        if self._process is None:
            self._start(rgb.shape[1], rgb.shape[0])
            if self._process is None:
                return
        assert self._process.stdin is not None
        try:
            self._process.stdin.write(self._fit(rgb).tobytes())
        except (BrokenPipeError, OSError):  # it ended: close() says why
            self._broken = True
            return
        self.frames += 1

    def close(self) -> bool:
        """Finish the file; True when it holds the frames."""
        if self._process is not None:
            with contextlib.suppress(BrokenPipeError, OSError):
                assert self._process.stdin is not None
                self._process.stdin.close()
            try:
                code = self._process.wait(timeout=300)
            except subprocess.TimeoutExpired:
                self._process.kill()
                code = self._process.wait()
            if (code != 0 or self._broken) and not self.error:
                self._log.seek(0)
                said = self._log.read().decode(errors='replace').strip().splitlines()
                self.error = (f'{self.encoder.name} failed (exit status {code})'
                              + (f': {said[-1]}' if said else ''))
        self._log.close()
        ok = not self.error and self.frames > 0
        if not ok:
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()
            self.error = self.error or 'no frames'
        return ok


def write_video(stem: Path, frames: Sequence[np.ndarray], fps: float,
                encoder: Encoder) -> VideoWriter:
    """All ``frames`` into one video (for tests and small tools); the closed writer."""
    writer = VideoWriter(stem, fps, encoder)
    for rgb in frames:
        writer.write(rgb)
    writer.close()
    return writer
