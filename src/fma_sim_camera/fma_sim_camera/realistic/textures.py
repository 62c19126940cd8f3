"""Procedural textures, deterministic per seed: wood grain, speckle, print, rubber, brushed metal.

A texture is a float32 (rows, columns) map of relative albedo changes, mostly within ±1: a
material multiplies its albedo by ``1 + strength · texture``. On a round part the columns run
along its axis and the rows across it; on a flat part they are image x and y from where the
part is pinned. Everything comes from numpy's PCG64 seeded with the caller's seed, so the
same seed gives the same textures bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
import math

import cv2
import numpy as np

Shape = tuple[int, int]


def smooth_noise(shape: Shape, cell_px: float, rng: np.random.Generator) -> np.ndarray:
    """Value noise: Gaussian values on a grid ``cell_px`` apart, bicubically interpolated."""
    rows, columns = shape
    grid = rng.standard_normal((math.ceil(rows / cell_px) + 3,
                                math.ceil(columns / cell_px) + 3)).astype(np.float32)
    big = cv2.resize(grid, None, fx=cell_px, fy=cell_px, interpolation=cv2.INTER_CUBIC)
    return _unit(big[:rows, :columns])


def fine_noise(shape: Shape, sigma_px: float, rng: np.random.Generator) -> np.ndarray:
    """White noise blurred by ``sigma_px``, scaled to unit deviation."""
    white = rng.standard_normal(shape).astype(np.float32)
    return _unit(cv2.GaussianBlur(white, (0, 0), sigma_px))


def streaks(shape: Shape, along_px: float, across_px: float,
            rng: np.random.Generator) -> np.ndarray:
    """Noise stretched along the columns: brushed metal, wood fibres."""
    white = rng.standard_normal(shape).astype(np.float32)
    return _unit(cv2.GaussianBlur(white, (0, 0), sigmaX=along_px, sigmaY=across_px))


def _unit(values: np.ndarray) -> np.ndarray:
    values = values - np.float32(values.mean())
    std = float(values.std())
    return np.ascontiguousarray(values / np.float32(std) if std > 0 else values,
                                dtype=np.float32)


def wood(shape: Shape, rng: np.random.Generator) -> np.ndarray:
    """Growth rings along the columns, wavy, with fibres: rings every 7–11 px."""
    rows, columns = shape
    period = float(rng.uniform(7.0, 11.0))
    y = np.arange(rows, dtype=np.float32)[:, None]
    # The rings wander slowly along the grain (columns) and hardly across it.
    warp = 1.5 * period * _unit(cv2.resize(smooth_noise((rows, max(columns // 6, 1)), 24.0, rng),
                                           (columns, rows), interpolation=cv2.INTER_LINEAR))
    rings = np.sin((2.0 * np.pi / period) * (y + warp))
    # Late wood is a narrow dark line: sharpen the ring's dark half.
    rings = np.where(rings < 0.0, -np.sqrt(np.maximum(-rings, 0.0)), 0.35 * rings)
    fibres = streaks(shape, 6.0, 0.6, rng)
    return _unit(0.8 * rings + 0.35 * fibres + 0.25 * smooth_noise(shape, 30.0, rng))


def speckle(shape: Shape, rng: np.random.Generator) -> np.ndarray:
    """A painted wall or a moulded part: fine grain over blotches."""
    return _unit(0.7 * fine_noise(shape, 0.8, rng) + 0.5 * smooth_noise(shape, 14.0, rng))


def printed(shape: Shape, rng: np.random.Generator) -> np.ndarray:
    """Paper with dark ink: lines of text-like marks and a few bold shapes, 0 or −1."""
    rows, columns = shape
    ink = np.zeros(shape, dtype=np.float32)
    line_gap = float(rng.uniform(7.0, 10.0))
    y = float(rng.uniform(3.0, line_gap))
    while y < rows - 3:
        x = float(rng.uniform(2.0, 8.0))
        while x < columns - 4:
            word = float(rng.uniform(4.0, 16.0))
            height = float(rng.uniform(2.0, 3.5))
            cv2.rectangle(ink, (int(x), int(y)), (int(min(x + word, columns - 2)), int(y + height)),
                          -1.0, thickness=-1)
            x += word + float(rng.uniform(2.5, 5.0))
        y += line_gap
    for _ in range(max(1, rows * columns // 6000)):
        centre = (int(rng.uniform(0, columns)), int(rng.uniform(0, rows)))
        cv2.circle(ink, centre, int(rng.uniform(4, 12)), -1.0, thickness=int(rng.uniform(1, 4)))
    paper = 0.06 * fine_noise(shape, 0.7, rng)
    return np.ascontiguousarray(cv2.GaussianBlur(ink, (0, 0), 0.6) + paper, dtype=np.float32)


def rubber(shape: Shape, rng: np.random.Generator) -> np.ndarray:
    """Moulded silicone: faint ribs across the axis (every 6 px) and a fine mottle."""
    columns = shape[1]
    ribs = np.sin((2.0 * np.pi / 6.0) * np.arange(columns, dtype=np.float32))[None, :]
    return _unit(0.6 * np.broadcast_to(ribs, shape) + speckle(shape, rng))


def brushed(shape: Shape, rng: np.random.Generator) -> np.ndarray:
    """Turned or brushed metal: fine streaks along the axis."""
    return _unit(streaks(shape, 8.0, 0.5, rng) + 0.3 * smooth_noise(shape, 20.0, rng))


def none(shape: Shape, rng: np.random.Generator) -> np.ndarray:
    return np.zeros(shape, dtype=np.float32)


TEXTURES: dict[str, Callable[[Shape, np.random.Generator], np.ndarray]] = {
    'wood': wood, 'speckle': speckle, 'printed': printed, 'rubber': rubber,
    'brushed': brushed, 'none': none}


def texture(kind: str, shape: Shape, seed: int, stream: int) -> np.ndarray:
    """The texture ``kind`` of (rows, columns) ``shape``, a function of (seed, stream) only."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), int(stream)])))
    made = TEXTURES[kind]((max(int(shape[0]), 1), max(int(shape[1]), 1)), rng)
    made.flags.writeable = False
    return made
