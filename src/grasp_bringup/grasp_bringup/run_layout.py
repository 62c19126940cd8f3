"""Where a demo run writes: ``runs/<timestamp>/`` and ``runs/latest`` pointing at it.

::

    runs/20250101-120000/
        report.md  figures.json  demo.log        every scenario together
        touch/
            bag/            rosbag2 MCAP directory of every topic of the experiment (the
                            camera as JPEG unless --record-raw)
            logs/           one log file per process
            run.json        what was started, how it ended
            report.md  figures.json  *.png  debug.mp4
        grasp_extract/ ...
    runs/latest -> 20250101-120000

The demo keeps the newest ``--keep-runs`` runs (5 by default) and removes older ones
(:func:`prune_runs`): only directories it made itself, named as above and holding its
``demo.log``; anything else under ``runs/`` stays.
"""

from __future__ import annotations

from collections.abc import Iterable
import contextlib
from datetime import datetime
import os
from pathlib import Path
import re
import shutil

LATEST = 'latest'
LOG_NAME = 'demo.log'  # the demo writes it first thing into every run directory
RUN_NAME = re.compile(r'^(\d{8}-\d{6})(?:-(\d+))?$')
DEFAULT_KEEP_RUNS = 5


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


def run_order(name: str) -> tuple[str, int] | None:
    """The sort key of a run directory's name (time, then its ``-N``), None for any other."""
    match = RUN_NAME.match(name)
    if match is None:
        return None
    return match.group(1), int(match.group(2) or 1)


def runs_to_remove(names: Iterable[str], keep: int) -> list[str]:
    """Of the run names ``names`` (others are ignored), the ones beyond the newest ``keep``,
    oldest first; ``keep`` 0 keeps every run."""
    if keep < 0:
        raise ValueError(f'keep {keep}: must be 0 (every run) or more')
    runs = sorted((key, name) for name in names if (key := run_order(name)) is not None)
    if keep == 0:
        return []
    return [name for _, name in runs[:-keep]]


def demo_runs(root: Path) -> list[Path]:
    """The run directories the demo made under ``root``: named as a run, a real directory
    (not a symlink) and holding a ``demo.log``; oldest first."""
    root = Path(root)
    if not root.is_dir():
        return []
    found = [p for p in root.iterdir()
             if run_order(p.name) is not None and p.is_dir() and not p.is_symlink()
             and (p / LOG_NAME).is_file()]
    return sorted(found, key=lambda p: run_order(p.name) or ('', 0))


def prune_runs(root: Path, keep: int, current: Path | None = None) -> list[tuple[Path, int]]:
    """Remove the demo's runs under ``root`` beyond the newest ``keep`` (``current``, the run
    in progress, always stays); the removed directories and their sizes."""
    runs = demo_runs(root)
    doomed = set(runs_to_remove([p.name for p in runs], keep))
    removed = []
    for path in runs:
        if path.name in doomed and (current is None or path.resolve() != Path(current).resolve()):
            size = directory_size(path)
            shutil.rmtree(path)
            removed.append((path, size))
    return removed


def directory_size(path: Path) -> int:
    """Bytes of the files under ``path`` (symlinks not followed)."""
    total = 0
    for folder, _, files in os.walk(path):
        for name in files:
            with contextlib.suppress(OSError):
                total += os.lstat(os.path.join(folder, name)).st_size
    return total


def megabytes(size: int) -> str:
    return f'{size / 1e6:.1f} MB' if size < 1e9 else f'{size / 1e9:.2f} GB'
