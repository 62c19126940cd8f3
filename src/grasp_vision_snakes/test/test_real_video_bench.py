"""bench/real_video.py as a user runs it, on a small folder in the DAVIS layout made here."""

from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

import cv2
import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[3] / 'bench' / 'real_video.py'
pytestmark = pytest.mark.skipif(not BENCH.is_file(), reason=f'{BENCH} is not in this tree')


def make_davis_folder(root: Path, name: str = 'disc', frames: int = 8) -> None:
    """A textured orange disc moving 3 px a frame over a textured grey-green ground."""
    rng = np.random.default_rng(0)
    images, masks = root / 'JPEGImages' / '480p' / name, root / 'Annotations' / '480p' / name
    images.mkdir(parents=True)
    masks.mkdir(parents=True)
    ground = cv2.resize(rng.integers(60, 140, (30, 40, 3)).astype(np.uint8), (160, 120),
                        interpolation=cv2.INTER_NEAREST)
    texture = cv2.resize(rng.integers(0, 40, (30, 40, 1)).astype(np.uint8), (160, 120),
                         interpolation=cv2.INTER_NEAREST)
    for index in range(frames):
        mask = np.zeros((120, 160), np.uint8)
        cv2.circle(mask, (50 + 3 * index, 60), 25, 255, -1)
        image = ground.copy()
        disc = np.dstack([200 + texture, 120 + texture, 40 + texture]).astype(np.uint8)
        image[mask > 0] = disc[mask > 0]
        cv2.imwrite(str(images / f'{index:05d}.jpg'), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(masks / f'{index:05d}.png'), mask)


def run_bench(*arguments, timeout=240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(BENCH), *arguments], capture_output=True,
                          text=True, timeout=timeout)


def test_the_benchmark_scores_every_method_and_times_track_bag(tmp_path):
    make_davis_folder(tmp_path / 'data')
    out = tmp_path / 'out' / 'real_video.json'
    result = run_bench('--data', str(tmp_path / 'data'), '--methods', 'tracker', 'hsv_box',
                       'still', 'skimage', '--track-bag', '--pictures', '4', '--json', str(out))
    assert result.returncode == 0, result.stderr
    report = json.loads(out.read_text())
    scores = report['sequences']['disc']
    assert set(scores) == {'tracker', 'hsv_box', 'still', 'skimage'}
    assert scores['tracker']['J'] > 0.85 and scores['tracker']['F'] > 0.85
    assert scores['still']['J'] < scores['tracker']['J']  # the disc moves 3 px a frame
    assert report['tracker_below_still'] == []
    assert report['tracker_status']['OK']['frames'] + report['tracker_status']['WARN']['frames'] \
        + report['tracker_status']['ERROR']['frames'] == 6  # first and last left out
    assert report['track_bag']['disc']['frames'] == 8
    assert 'disc' in result.stdout and 'mean' in result.stdout
    assert sorted(p.name for p in (out.parent / 'real_video' / 'disc').iterdir()) == \
        ['00000.jpg', '00004.jpg']


def test_a_folder_that_is_not_in_the_davis_layout_is_refused_clearly(tmp_path):
    result = run_bench('--data', str(tmp_path))
    assert result.returncode == 2
    assert 'DAVIS layout' in result.stderr
    make_davis_folder(tmp_path / 'data')
    result = run_bench('--data', str(tmp_path / 'data'), '--sequences', 'nope')
    assert result.returncode == 2 and 'no such sequence' in result.stderr
