"""Where ``camera_info_url`` points: the URL forms of ROS's camera_info_manager, as a path.

* ``file:///abs/path.yaml``: an absolute path (percent-escapes decoded);
* ``package://<pkg>/<path>``: ``<prefix>/share/<pkg>/<path>`` of the first prefix of
  ``AMENT_PREFIX_PATH`` that has ``share/<pkg>``, so a calibration installed with a package
  is found wherever the workspace is;
* anything else without a scheme: a plain path (``~`` expanded, relative to the working
  directory);
* ``''``: no calibration.

Only where the file is; :func:`fma_sim_camera.camera_calibration.load_calibration` reads it.
"""

from __future__ import annotations

from collections.abc import Sequence
import os
from pathlib import Path
import re
from urllib.parse import unquote, urlsplit

from fma_sim_camera.camera_calibration import CalibrationError

_SCHEME = re.compile(r'^([A-Za-z][A-Za-z0-9+.-]*)://')


def ament_prefixes() -> list[str]:
    return [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def resolve_camera_info_url(url: str, prefixes: Sequence[str] | None = None) -> Path | None:
    """The file ``url`` names, or None for ``''``; ``prefixes`` default to AMENT_PREFIX_PATH.

    Raises :class:`CalibrationError` for a URL that names no file (an unknown scheme, a
    relative ``file://``, a package that is not installed); the file itself may not exist.
    """
    text = url.strip()
    if not text:
        return None
    match = _SCHEME.match(text)
    if match is None:
        return Path(text).expanduser()
    scheme = match.group(1).lower()
    if scheme == 'file':
        return _file_url(text)
    if scheme == 'package':
        return _package_url(text, ament_prefixes() if prefixes is None else prefixes)
    raise CalibrationError(f'camera_info_url {text!r}: unsupported scheme {scheme}:// (use '
                           'file:///abs/path.yaml, package://<pkg>/<path> or a plain path)')


def _file_url(url: str) -> Path:
    parts = urlsplit(url)
    if parts.netloc not in ('', 'localhost') or not parts.path.startswith('/'):
        raise CalibrationError(f'camera_info_url {url!r}: a file URL needs an absolute path, '
                               'three slashes: file:///abs/path.yaml')
    return Path(unquote(parts.path))


def _package_url(url: str, prefixes: Sequence[str]) -> Path:
    package, _, relative = url[len('package://'):].partition('/')
    relative = unquote(relative).lstrip('/')
    if not package or not relative:
        raise CalibrationError(f'camera_info_url {url!r}: a package URL is '
                               'package://<package>/<path inside its share directory>')
    for prefix in prefixes:
        share = Path(prefix) / 'share' / package
        if share.is_dir():
            return share / relative
    raise CalibrationError(f'camera_info_url {url!r}: package {package} is not in '
                           f'AMENT_PREFIX_PATH ({len(prefixes)} prefixes; is it built and '
                           'install/setup.bash sourced?)')
