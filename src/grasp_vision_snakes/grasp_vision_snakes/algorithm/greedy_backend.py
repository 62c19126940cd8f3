"""Which implementation runs the greedy fit (and the contact distance): the compiled kernels
or the numpy references.

:attr:`GreedyParameters.kernel <grasp_vision_snakes.algorithm.greedy.GreedyParameters>`:

- ``numpy``: :func:`greedy.fit_snakes`, the reference;
- ``numba``: :func:`greedy_kernel.fit_snakes`, the same fit compiled (the same values);
- ``auto`` (the default): ``numba`` where numba imports and the kernel compiles.

The contact distance follows the same choice (:func:`outline_distance_for`): the tracker
that measures its own contacts (``publish_contacts``) runs :mod:`distance_kernel` where the
fit runs on numba, else :func:`grasp_common.collision.outline_distance`; so does the
near-contact refit (:func:`near_contact_kernels_for`, :mod:`gap_kernel`).

Where numba is missing, or the kernel fails to compile, the fit runs on numpy, and says why
once: a warning on the logger ``grasp_vision_snakes.greedy`` (or, after :func:`warm_up`, in the
:class:`KernelChoice` it returns, for its caller to report). The kernel compiles on its first
call, for seconds (from numba's on-disk cache, a fraction of a second): :func:`warm_up` makes
that call on a tiny snake, so that a node can do it before its first frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import importlib
import logging
from types import ModuleType

import numpy as np

from grasp_common.collision import outline_distance
from grasp_common.polygons import Points
from grasp_vision_snakes.algorithm import greedy
from grasp_vision_snakes.algorithm.features import FeatureMaps
from grasp_vision_snakes.algorithm.gap_fit import coverage_table
from grasp_vision_snakes.algorithm.greedy import FitResult, GreedyParameters
from grasp_vision_snakes.algorithm.near_contact import NUMPY_KERNELS, NearContactKernels

LOGGER = logging.getLogger('grasp_vision_snakes.greedy')


@dataclass(frozen=True)
class KernelChoice:
    """What runs the fit for a requested ``kernel``, and why when it is not what was asked."""

    requested: str  # 'auto', 'numba' or 'numpy'
    used: str  # 'numba' or 'numpy'
    reason: str = ''  # why numba is not used (empty when it is, or numpy was asked for)

    @property
    def fell_back(self) -> bool:
        """numba was wanted (asked for, or 'auto') and numpy runs instead."""
        return self.requested != 'numpy' and self.used == 'numpy'

    def describe(self) -> str:
        """One line for a log: which implementation fits, and why."""
        if self.used == 'numba':
            return f'greedy fit: numba kernel (kernel: {self.requested})'
        if self.requested == 'numpy':
            return 'greedy fit: numpy (kernel: numpy)'
        return f'greedy fit: numpy, not numba (kernel: {self.requested}): {self.reason}'


class _Compiled:
    """The kernel modules once imported, or why they cannot be used (for this process)."""

    def __init__(self) -> None:
        self.module: ModuleType | None = None
        self.distance: ModuleType | None = None
        self.gap: ModuleType | None = None
        self.reason = ''  # set once numba has failed: what went wrong
        self.said = False  # the fallback has been reported

    def get(self) -> ModuleType | None:
        if self.module is None and not self.reason:
            try:
                self.module = importlib.import_module(f'{__package__}.greedy_kernel')
                self.distance = importlib.import_module(f'{__package__}.distance_kernel')
                self.gap = importlib.import_module(f'{__package__}.gap_kernel')
            except Exception as error:  # ImportError, or numba's own (its numpy too new ...)
                self.fail(f'numba is not importable ({type(error).__name__}: {error})')
        return self.module

    def fail(self, reason: str) -> None:
        self.module, self.distance, self.gap, self.reason = None, None, None, reason


_COMPILED = _Compiled()


def choose(requested: str) -> KernelChoice:
    """What runs the fit for ``requested`` (one of :data:`greedy.KERNELS`). Imports numba
    the first time numba is wanted; does not compile (:func:`warm_up` does)."""
    if requested not in greedy.KERNELS:
        raise ValueError(f'kernel must be one of {", ".join(greedy.KERNELS)}, got {requested!r}')
    if requested == 'numpy':
        return KernelChoice(requested, 'numpy')
    if _COMPILED.get() is None:
        return KernelChoice(requested, 'numpy', _COMPILED.reason)
    return KernelChoice(requested, 'numba')


def _numba_failed(error: Exception) -> None:
    _COMPILED.fail(f'the numba kernel failed to compile ({type(error).__name__}: '
                   f'{str(error).strip().splitlines()[0] if str(error).strip() else ""})')


def _say_once(choice: KernelChoice) -> None:
    if choice.fell_back and not _COMPILED.said:
        _COMPILED.said = True
        LOGGER.warning(choice.describe())


def fit_snakes(
    snakes: list[np.ndarray],
    maps: FeatureMaps,
    params: GreedyParameters,
    image_size: tuple[int, int],
    max_iterations: list[int] | None = None,
) -> FitResult:
    """:func:`greedy.fit_snakes` by the implementation ``params.kernel`` chooses."""
    choice = choose(params.kernel)
    module = _COMPILED.module
    if choice.used == 'numba' and module is not None:
        try:
            return module.fit_snakes(snakes, maps, params, image_size, max_iterations)
        except _compile_errors() as error:
            _numba_failed(error)
            choice = choose(params.kernel)
    _say_once(choice)
    return greedy.fit_snakes(snakes, maps, params, image_size, max_iterations)


def outline_distance_for(requested: str) -> Callable[[Points, Points], float]:
    """The outline distance to measure contacts with, for the fit's ``kernel``: the compiled
    one where the fit runs on numba (and it compiled), else the numpy reference."""
    choice = choose(requested)
    distance = _COMPILED.distance
    if choice.used != 'numba' or distance is None:
        return outline_distance

    def compiled(a: Points, b: Points) -> float:
        kernel = _COMPILED.distance
        if kernel is not None:
            try:
                return kernel.compiled_outline_distance(a, b)
            except _compile_errors() as error:
                _numba_failed(error)
                _say_once(choose(requested))
        return outline_distance(a, b)
    return compiled


def near_contact_kernels_for(requested: str) -> NearContactKernels:
    """The near-contact refit's loops for the fit's ``kernel``: compiled (:mod:`gap_kernel`)
    where the fit runs on numba, else the numpy references (either way the same fit, to
    rounding)."""
    choice = choose(requested)
    if choice.used != 'numba' or _COMPILED.gap is None:
        return NUMPY_KERNELS

    def distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
        kernel = _COMPILED.gap
        if kernel is not None:
            try:
                return kernel.outline_distances(np.ascontiguousarray(points, np.float64),
                                                np.ascontiguousarray(polygon, np.float64))
            except _compile_errors() as error:
                _numba_failed(error)
                _say_once(choose(requested))
        return NUMPY_KERNELS.distances(points, polygon)

    def search(profiles: np.ndarray, line_a: np.ndarray, line_b: np.ndarray,
               gap: np.ndarray, a: np.ndarray, b: np.ndarray, sigma: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        kernel = _COMPILED.gap
        if kernel is not None:
            start, step, table = coverage_table(sigma)
            try:
                return kernel.grid_best(*(np.ascontiguousarray(x, np.float64) for x in (
                    profiles, line_a, line_b, gap, a, b)), start, step, table)
            except _compile_errors() as error:
                _numba_failed(error)
                _say_once(choose(requested))
        return NUMPY_KERNELS.search(profiles, line_a, line_b, gap, a, b, sigma)

    return NearContactKernels(distances, search, outline_distance_for(requested))


def _compile_errors() -> tuple[type[Exception], ...]:
    """What a failing compilation raises: numba's errors (typing, lowering) and LLVM's."""
    import numba.core.errors

    return (numba.core.errors.NumbaError, RuntimeError)


def warm_up(requested: str = 'auto') -> KernelChoice:
    """Compile the kernels (or load them from numba's cache) by fitting a tiny snake and
    measuring its distance to another, so that the first frame does not wait for them;
    what runs the fit. Reports nothing itself: the
    caller says :meth:`KernelChoice.describe` (a fallback is then not logged again)."""
    choice = choose(requested)
    module, distance, gap = _COMPILED.module, _COMPILED.distance, _COMPILED.gap
    if choice.used == 'numba' and module is not None and distance is not None \
            and gap is not None:
        try:
            snake, maps = _tiny_scene()
            module.fit_snakes([snake], maps, GreedyParameters(max_iterations=2), (16, 16))
            distance.compiled_outline_distance(snake, snake + 10.0)
            gap.outline_distances(snake, snake + 10.0)
            profiles, candidates = np.zeros((1, 4, 3)), np.zeros((1, 2))
            start, step, table = coverage_table(0.5)
            gap.grid_best(profiles, profiles, profiles, np.zeros((1, 3)), candidates,
                          candidates, start, step, table)
        except _compile_errors() as error:
            _numba_failed(error)
            choice = choose(requested)
    _COMPILED.said = _COMPILED.said or choice.fell_back
    return choice


def _tiny_scene() -> tuple[np.ndarray, FeatureMaps]:
    """A square snake on a 16×16 region with an edge: maps of the tracker's types (int16
    edge strength, float32 object fraction), for which the kernel is compiled."""
    from grasp_vision_snakes.algorithm.features import Region

    size = 16
    edge = np.zeros((size, size), np.int16)
    edge[4:12, 4:12] = 100
    fraction = np.zeros((size, size), np.float32)
    fraction[5:11, 5:11] = 1.0
    region = Region(0, 0, size, size)
    maps = FeatureMaps(
        edge=edge.ravel(), fraction=fraction.ravel(), regions=[region],
        masks=[(fraction > 0.5).astype(np.uint8) * 255], offsets=np.zeros(1, np.intp),
        widths=np.full(1, size, np.intp), heights=np.full(1, size, np.intp),
        x0=np.zeros(1, np.intp), y0=np.zeros(1, np.intp))
    snake = np.array([[4.0, 4.0], [4.0, 11.0], [11.0, 11.0], [11.0, 4.0]])
    return snake, maps


def main() -> None:
    """``python -m grasp_vision_snakes.algorithm.greedy_backend``: compile the kernels into
    numba's cache (``make build`` does, so that no node compiles it on its first start) and
    say what runs the fit."""
    import time

    started = time.perf_counter()
    choice = warm_up()
    print(f'{choice.describe()}: ready in {time.perf_counter() - started:.1f} s')


if __name__ == '__main__':
    main()
