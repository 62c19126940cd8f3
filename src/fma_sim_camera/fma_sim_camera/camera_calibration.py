"""A camera's calibration: what ``sensor_msgs/CameraInfo`` says about every frame.

Read from the standard ROS calibration YAML, the file ``camera_calibration`` writes and
``camera_calibration_parsers`` reads (neither is installable from PyPI, hence this parser)::

    image_width: 640
    image_height: 480
    camera_name: side_camera
    camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}
    distortion_model: plumb_bob
    distortion_coefficients: {rows: 1, cols: 5, data: [k1, k2, t1, t2, k3]}
    rectification_matrix: {rows: 3, cols: 3, data: [...]}
    projection_matrix: {rows: 3, cols: 4, data: [...]}

Every key is required except ``camera_name`` (as in ``camera_calibration_parsers``, which
calls a nameless camera ``unknown``). A bad file is a :class:`CalibrationError` whose
message names the file and the key, never a wrong CameraInfo.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

#: The keys of a calibration file, in the order ``camera_calibration`` writes them.
KEYS = ('image_width', 'image_height', 'camera_name', 'camera_matrix', 'distortion_model',
        'distortion_coefficients', 'rectification_matrix', 'projection_matrix')
_OPTIONAL = ('camera_name',)
#: Coefficients each distortion model of sensor_msgs/distortion_models.h takes; other models
#: are passed on as they are.
DISTORTION_COEFFICIENTS = {'plumb_bob': 5, 'rational_polynomial': 8, 'equidistant': 4}
_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


class CalibrationError(ValueError):
    """A calibration that cannot be used; the message says which file and what is wrong."""


@dataclass(frozen=True)
class CameraCalibration:
    """The fields of a CameraInfo: matrices row-major, sizes in pixels."""

    width: int
    height: int
    k: tuple[float, ...]  # 3x3 intrinsics
    d: tuple[float, ...]  # distortion coefficients of distortion_model
    r: tuple[float, ...]  # 3x3 rectification
    p: tuple[float, ...]  # 3x4 projection
    distortion_model: str = 'plumb_bob'
    camera_name: str = ''

    @classmethod
    def pinhole(cls, k: np.ndarray, width: int, height: int) -> CameraCalibration:
        """A distortion-free pinhole camera with intrinsics ``k`` (P = [K | 0], R = I)."""
        p = np.hstack((np.asarray(k, dtype=float), np.zeros((3, 1))))
        return cls(width=width, height=height, k=tuple(float(v) for v in np.ravel(k)),
                   d=(0.0,) * 5, r=_IDENTITY, p=tuple(float(v) for v in p.ravel()))

    def camera_matrix(self) -> np.ndarray:
        return np.array(self.k, dtype=float).reshape(3, 3)


def size_mismatch(calibration: CameraCalibration, width: int, height: int) -> str | None:
    """Why a calibration does not fit frames of ``width`` x ``height``, or None if it does.

    The intrinsics scale with the image, so a calibration made at another size puts the
    principal point and the focal length in the wrong place.
    """
    if (calibration.width, calibration.height) == (width, height):
        return None
    name = f' of {calibration.camera_name}' if calibration.camera_name else ''
    return (f'the calibration{name} is for {calibration.width}x{calibration.height} images but '
            f'the frames are {width}x{height}: its intrinsics do not fit them (calibrate at '
            'the size you capture at)')


def load_calibration(path: str | Path) -> CameraCalibration:
    """The calibration in the YAML file ``path``."""
    path = Path(path)
    if not path.exists():
        raise CalibrationError(f'camera calibration file {path} does not exist')
    if not path.is_file():
        raise CalibrationError(f'camera calibration {path} is not a file')
    try:
        text = path.read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as error:
        raise CalibrationError(f'cannot read the camera calibration {path}: {error}') from None
    return parse_calibration(text, str(path))


def parse_calibration(text: str, origin: str = 'camera calibration') -> CameraCalibration:
    """The calibration in the YAML ``text``; ``origin`` (a file name) starts every error."""
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark else ''
        raise CalibrationError(f'{origin} is not YAML{where}: '
                               f'{getattr(error, "problem", None) or error}') from None
    if not isinstance(document, dict):
        raise CalibrationError(f'{origin} is not a camera calibration: expected a mapping of '
                               f'{", ".join(KEYS)}, got {_kind(document)}')
    missing = [key for key in KEYS if key not in document and key not in _OPTIONAL]
    if missing:
        raise CalibrationError(f'{origin}: missing {", ".join(missing)} (a camera calibration '
                               f'has {", ".join(KEYS)})')
    width = _size(document, 'image_width', origin)
    height = _size(document, 'image_height', origin)
    model = document['distortion_model']
    if not isinstance(model, str) or not model.strip():
        raise CalibrationError(f'{origin}: distortion_model must be a name such as plumb_bob, '
                               f'got {model!r}')
    model = model.strip()
    d = _matrix(document, 'distortion_coefficients', origin, rows=1, cols=None)
    expected = DISTORTION_COEFFICIENTS.get(model)
    if expected is not None and len(d) != expected:
        raise CalibrationError(f'{origin}: distortion model {model} takes {expected} '
                               f'distortion_coefficients, got {len(d)}')
    name = document.get('camera_name')
    return CameraCalibration(
        width=width, height=height,
        k=_matrix(document, 'camera_matrix', origin, rows=3, cols=3),
        d=d,
        r=_matrix(document, 'rectification_matrix', origin, rows=3, cols=3),
        p=_matrix(document, 'projection_matrix', origin, rows=3, cols=4),
        distortion_model=model,
        camera_name='' if name is None else str(name))


def _kind(value: Any) -> str:
    return 'nothing' if value is None else f'a {type(value).__name__}'


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _size(document: dict[str, Any], key: str, origin: str) -> int:
    value = document[key]
    if not _integer(value) or value <= 0:
        raise CalibrationError(f'{origin}: {key} must be a positive number of pixels, '
                               f'got {value!r}')
    return value


def _matrix(document: dict[str, Any], key: str, origin: str, rows: int,
            cols: int | None) -> tuple[float, ...]:
    """``{rows, cols, data}`` of ``rows`` x ``cols`` (any number of columns if None)."""
    shape = f'{rows}x{cols if cols is not None else "N"}'
    node = document[key]
    if not isinstance(node, dict) or not {'rows', 'cols', 'data'} <= node.keys():
        raise CalibrationError(f'{origin}: {key} must be a mapping of rows, cols and data '
                               f'(a {shape} matrix), got {node!r}')
    got_rows, got_cols, data = node['rows'], node['cols'], node['data']
    if not (_integer(got_rows) and _integer(got_cols)) or got_rows < 0 or got_cols < 0:
        raise CalibrationError(f'{origin}: {key} rows and cols must be counts, got '
                               f'{got_rows!r} and {got_cols!r}')
    if got_rows != rows or (cols is not None and got_cols != cols):
        raise CalibrationError(f'{origin}: {key} must be {shape}, got {got_rows}x{got_cols}')
    if not isinstance(data, list) or len(data) != got_rows * got_cols:
        count = len(data) if isinstance(data, list) else _kind(data)
        raise CalibrationError(f'{origin}: {key} is {got_rows}x{got_cols}, so its data needs '
                               f'{got_rows * got_cols} numbers, got {count}')
    values = [_number(value) for value in data]
    if None in values:
        bad = next(v for v, n in zip(data, values, strict=True) if n is None)
        raise CalibrationError(f'{origin}: {key} holds {bad!r}, not a finite number')
    return tuple(v for v in values if v is not None)


def _number(value: Any) -> float | None:
    """``value`` as a finite float, or None.

    YAML 1.1 (PyYAML) reads ``1e-05``, as yaml-cpp writes small numbers, as a string: a
    string that is a number is one.
    """
    if isinstance(value, bool):
        return None
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            return None
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)
