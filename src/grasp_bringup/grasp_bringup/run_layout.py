"""Where a demo run writes: ``runs/<timestamp>/`` and ``runs/latest`` pointing at it.

::

    runs/20250101-120000/
        report.md  figures.json  demo.log        every scenario together
        touch/
            bag/            rosbag2 MCAP directory of every topic of the experiment
            logs/           one log file per process
            run.json        what was started, how it ended
            report.md  figures.json  *.png  debug.mp4
        grasp_extract/ ...
    runs/latest -> 20250101-120000
"""

from __future__ import annotations

import contextlib
from datetime import datetime
import os
from pathlib import Path

LATEST = 'latest'


def new_run_directory(root: Path, now: datetime | None = None) -> Path:
    """A fresh ``root/<YYYYmmdd-HHMMSS>`` (``-2``, ``-3`` ... when that second is taken)."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    stamp = (now or datetime.now()).strftime('%Y%m%d-%H%M%S')
    for suffix in ['', *(f'-{n}' for n in range(2, 1000))]:
        candidate = root / f'{stamp}{suffix}'
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        return candidate
    raise FileExistsError(f'{root}: no free run directory for {stamp}')


def point_latest(root: Path, run_dir: Path) -> Path:
    """Make ``root/latest`` a relative symlink to ``run_dir``, replacing it atomically."""
    root = Path(root)
    link = root / LATEST
    if link.exists() and not link.is_symlink():
        raise FileExistsError(f'{link} exists and is not a symlink; not replacing it')
    temporary = root / f'.{LATEST}.{os.getpid()}'
    with contextlib.suppress(FileNotFoundError):
        temporary.unlink()
    temporary.symlink_to(os.path.relpath(run_dir, root))
    os.replace(temporary, link)
    return link
