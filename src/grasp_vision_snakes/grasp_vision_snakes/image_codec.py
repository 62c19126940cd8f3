"""sensor_msgs/Image and CompressedImage payloads to RGB arrays and back (no ROS here).

Works on the message fields, so the same code serves the node (rclpy messages) and offline
tools. No cv_bridge: it is not on PyPI, and these few encodings are all a tracker needs.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np

# encoding -> (channels, dtype, conversion to RGB or None)
_ENCODINGS = {
    'rgb8': (3, np.uint8, None),
    'bgr8': (3, np.uint8, cv2.COLOR_BGR2RGB),
    'rgba8': (4, np.uint8, cv2.COLOR_RGBA2RGB),
    'bgra8': (4, np.uint8, cv2.COLOR_BGRA2RGB),
    'mono8': (1, np.uint8, cv2.COLOR_GRAY2RGB),
    '8UC1': (1, np.uint8, cv2.COLOR_GRAY2RGB),
    '8UC3': (3, np.uint8, None),
    'mono16': (1, np.uint16, cv2.COLOR_GRAY2RGB),
    '16UC1': (1, np.uint16, cv2.COLOR_GRAY2RGB),
    'bayer_rggb8': (1, np.uint8, cv2.COLOR_BayerRGGB2RGB),
    'bayer_bggr8': (1, np.uint8, cv2.COLOR_BayerBGGR2RGB),
    'bayer_gbrg8': (1, np.uint8, cv2.COLOR_BayerGBRG2RGB),
    'bayer_grbg8': (1, np.uint8, cv2.COLOR_BayerGRBG2RGB),
}
SUPPORTED_ENCODINGS = tuple(_ENCODINGS)


class ImageDecodeError(ValueError):
    """An image the tracker cannot read: unknown encoding, or data that does not fit."""


def image_to_rgb(
    encoding: str, width: int, height: int, step: int, data: bytes, is_bigendian: int = 0
) -> np.ndarray:
    """An (H, W, 3) uint8 RGB array from the fields of a sensor_msgs/Image.

    16-bit images keep their top 8 bits (mono16 → mono8), as cv_bridge would for display.
    Raises :class:`ImageDecodeError` with the reason.
    """
    if encoding not in _ENCODINGS:
        raise ImageDecodeError(
            f'unsupported image encoding {encoding!r}; supported: {", ".join(_ENCODINGS)}'
        )
    channels, dtype, conversion = _ENCODINGS[encoding]
    if width <= 0 or height <= 0:
        raise ImageDecodeError(f'image of {width}×{height} pixels has no data')
    item = np.dtype(dtype).itemsize
    row = width * channels * item
    if step < row:
        raise ImageDecodeError(f'{encoding} step {step} is less than width × pixel size {row}')
    if len(data) < step * height:
        raise ImageDecodeError(
            f'{encoding} {width}×{height} needs {step * height} bytes (step {step}), '
            f'got {len(data)}'
        )
    buffer = np.frombuffer(data, dtype=np.uint8, count=step * height).reshape(height, step)
    pixels: np.ndarray = buffer[:, :row]
    if item == 2:
        order: Literal['>', '<'] = '>' if is_bigendian else '<'
        pixels = pixels.copy().view(np.dtype(dtype).newbyteorder(order))
        pixels = (pixels >> 8).astype(np.uint8)
    shape = (height, width, channels) if channels > 1 else (height, width)
    image = pixels.reshape(shape)
    image = np.ascontiguousarray(image)
    if conversion is None:
        return image
    return cv2.cvtColor(image, conversion)


def compressed_to_rgb(image_format: str, data: bytes) -> np.ndarray:
    """Decode a sensor_msgs/CompressedImage (jpeg or png) to (H, W, 3) uint8 RGB."""
    kind = image_format.split(';')[0].strip().lower()
    if not any(name in image_format.lower() for name in ('jpeg', 'jpg', 'png')):
        raise ImageDecodeError(f'unsupported compressed format {image_format!r}: jpeg or png')
    decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if decoded is None:
        raise ImageDecodeError(
            f'could not decode {kind or "compressed"} image of {len(data)} bytes'
        )
    return cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)
