"""Tracks one snake per object through a sequence of frames (no ROS here).

Per frame: initialise the objects that ask for it (a polygon given by the user, or the
largest region of the object's colour), fit every snake with the greedy iteration (all
snakes in one batch), resample them, judge each one (tracking, degraded or lost), and give
its outline refined to sub-pixel precision (:mod:`~grasp_vision_snakes.subpixel`; the snake
tracked on to the next frame stays on whole pixels, as the greedy iteration wants). A lost
snake is re-initialised from its colour when ``auto_reinitialize`` is on; otherwise, and when
its colour is nowhere to be seen, it is reported lost and no polygon is given for it.

Both the ``snake_tracker`` node and ``track_bag`` drive this class: one code path.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from grasp_vision_snakes.colour_model import HsvRange, learn_hsv_range, polygon_mask
from grasp_vision_snakes.features import FeatureMaps, Region, compute_feature_maps
from grasp_vision_snakes.geometry import (
    InvalidPolygonError,
    Points,
    as_polygon,
    centroid,
    object_on_left,
    remove_folds,
    resample,
    signed_area,
    split_curved_segments,
)
from grasp_vision_snakes.greedy import GreedyParameters, fit_snakes
from grasp_vision_snakes.initialisation import polygon_from_colour
from grasp_vision_snakes.subpixel import refine_outlines
from grasp_vision_snakes.track_status import (
    LossThresholds,
    TrackLevel,
    assess_track,
)


@dataclass(frozen=True)
class TrackerParameters:
    greedy: GreedyParameters = field(default_factory=GreedyParameters)
    loss: LossThresholds = field(default_factory=LossThresholds)
    search_margin_px: int = 24  # features are computed this far around each snake
    edge_blur_sigma: float = 1.0  # Gaussian blur before the Sobel gradient, px
    mask_closing_px: int = 2  # closes specular holes in the colour mask
    resample: bool = True
    min_segment_px: float = 3.0
    max_segment_px: float = 12.0
    point_spacing_px: float = 8.0  # spacing of automatically initialised snakes
    auto_reinitialize: bool = True
    reference_area_rate: float = 0.05  # how fast the reference area follows a good track
    settling_frames: int = 5  # after an initialisation the reference area is the snake's
    motion_prediction: bool = True  # start each frame's fit shifted by the object's velocity
    velocity_smoothing: float = 0.5  # weight of the newest displacement in the velocity
    subpixel_outline: bool = True  # publish the outline refined onto the edge (sub-pixel)
    # Points are added to the published (refined) outline where it bends, until no chord is
    # further than this from the curve (8 px chords cut a fingertip of radius 16 px by 0.5 px).
    # 0: the snake's own points only.
    outline_max_sagitta_px: float = 0.1


@dataclass(frozen=True)
class ObjectSpec:
    """An object to track: a name, and an initial polygon and/or a colour range."""

    name: str
    polygon: Points | None = None
    colour: HsvRange | None = None


@dataclass(frozen=True)
class ObjectResult:
    """What the tracker says about one object after one frame."""

    name: str
    polygon: Points | None  # None when the object is lost
    level: TrackLevel
    message: str
    iterations: int = 0
    points_moved: int = 0
    area: float = 0.0
    energy: float = 0.0
    colour_fraction: float = 0.0
    edge_fraction: float = 0.0  # share of points whose neighbourhood straddles the outline


@dataclass
class _ObjectState:
    spec: ObjectSpec
    colour: HsvRange | None
    snake: Points | None = None
    reference_area: float = 0.0
    pending_polygon: Points | None = None
    pending_colour_init: bool = False
    lost_reason: str = 'not initialised yet'
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))  # px per frame
    frames_since_start: int = 0
    snake_centre: np.ndarray | None = None  # centroid(snake) once computed, else None

    def start(self, polygon: Points) -> None:
        """A fresh snake: its own reference area, no motion yet.

        A hand-placed or colour-found polygon is only roughly the object: while the snake
        settles onto the outline, its reference area follows it.
        """
        self.snake = polygon
        self.snake_centre = None
        self.reference_area = abs(signed_area(polygon))
        self.velocity = np.zeros(2)
        self.frames_since_start = 0

    def snake_centroid(self) -> np.ndarray:
        """centroid(snake), computed once per snake (the previous frame's judge has it)."""
        if self.snake_centre is None:
            self.snake_centre = centroid(self.snake)
        return self.snake_centre


def _validated_frame(rgb: np.ndarray) -> np.ndarray:
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 \
            or rgb.shape[2] != 3 or rgb.shape[0] < 8 or rgb.shape[1] < 8:
        raise ValueError(
            'the tracker takes (H, W, 3) uint8 RGB frames of at least 8×8, got '
            f'{getattr(rgb, "dtype", type(rgb))} {getattr(rgb, "shape", "")}'
        )
    return rgb


def _border_fraction(snake: Points, width: int, height: int) -> float:
    """Share of the points on (or beyond) the border of a width × height image."""
    right, bottom = snake.max(axis=0).tolist()
    if snake.min() > 0 and right < width - 1 and bottom < height - 1:
        return 0.0  # the common case, in three reductions
    on_border = (snake <= 0).any(axis=1) | (snake >= (width - 1, height - 1)).any(axis=1)
    return float(on_border.mean())


def colour_fraction_inside(polygon: Points, mask: np.ndarray, region: Region) -> float:
    """Share of the pixels enclosed by ``polygon`` that the colour mask accepts."""
    inside = polygon_mask(mask.shape, polygon, (region.x0, region.y0))
    total = cv2.countNonZero(inside)
    if total == 0:
        return 0.0
    return cv2.countNonZero(cv2.bitwise_and(inside, mask, dst=inside)) / total


class SnakeTracker:
    """One snake per object, tracked frame after frame."""

    def __init__(self, objects: list[ObjectSpec], params: TrackerParameters | None = None):
        names = [o.name for o in objects]
        if not names:
            raise ValueError('give at least one object to track')
        if len(set(names)) != len(names):
            raise ValueError(f'object names must be unique, got {names}')
        self.params = params or TrackerParameters()
        self._states: dict[str, _ObjectState] = {}
        for spec in objects:
            if spec.polygon is None and spec.colour is None:
                raise ValueError(
                    f'object {spec.name!r} needs an initial polygon or a colour range'
                )
            state = _ObjectState(spec=spec, colour=spec.colour)
            if spec.polygon is not None:
                state.pending_polygon = object_on_left(as_polygon(spec.polygon))
            else:
                state.pending_colour_init = True
            self._states[spec.name] = state

    @property
    def names(self) -> list[str]:
        return list(self._states)

    def snake(self, name: str) -> Points | None:
        return self._states[name].snake

    def colour(self, name: str) -> HsvRange | None:
        return self._states[name].colour

    def set_parameters(self, params: TrackerParameters) -> None:
        self.params = params

    def set_polygon(self, name: str, polygon) -> None:
        """(Re)initialise ``name`` from a polygon on the next frame (any winding).

        Raises KeyError for an unknown object and InvalidPolygonError for a bad polygon.
        Without a configured colour range, the colour is learned anew inside it.
        """
        if name not in self._states:
            raise KeyError(f'unknown object {name!r}; tracking {self.names}')
        self._states[name].pending_polygon = object_on_left(as_polygon(polygon))

    def set_colour(self, name: str, colour: HsvRange | None) -> None:
        """Use ``colour`` from now on; None goes back to learning it inside the polygon."""
        if name not in self._states:
            raise KeyError(f'unknown object {name!r}; tracking {self.names}')
        state = self._states[name]
        state.spec = replace(state.spec, colour=colour)
        if colour is not None:
            state.colour = colour

    def reinitialise(self, names: list[str] | None = None) -> list[str]:
        """Re-run automatic initialisation from colour; returns the objects that can't."""
        without_colour = []
        for name in names or self.names:
            state = self._states[name]
            if state.colour is None:
                without_colour.append(name)
            else:
                state.pending_colour_init = True
        return without_colour

    def _initialise(self, state: _ObjectState, rgb: np.ndarray) -> str | None:
        """Apply a pending initialisation; returns a note of what was done, or None."""
        if state.pending_polygon is not None:
            polygon, state.pending_polygon = state.pending_polygon, None
            state.pending_colour_init = False
            if state.spec.colour is None:
                try:
                    state.colour = learn_hsv_range(rgb, polygon)
                except ValueError as error:
                    state.snake, state.lost_reason = None, f'cannot learn colour: {error}'
                    return None
            state.start(polygon)
            return 'initialised from polygon'
        lost_and_may_retry = (
            state.snake is None and state.colour is not None and self.params.auto_reinitialize
        )
        if state.pending_colour_init or lost_and_may_retry:
            state.pending_colour_init = False
            found = self._from_colour(state, rgb)
            return 'initialised from colour' if found else None
        return None

    def _from_colour(self, state: _ObjectState, rgb: np.ndarray) -> bool:
        polygon = polygon_from_colour(
            rgb, state.colour, self.params.point_spacing_px, self.params.loss.min_area_px
        )
        if polygon is None:
            state.snake, state.lost_reason = None, 'lost: its colour is nowhere in the image'
            return False
        state.start(polygon)
        return True

    def process(self, rgb: np.ndarray) -> list[ObjectResult]:
        """Track every object in ``rgb`` ((H, W, 3) uint8); one result per object, in order."""
        rgb = _validated_frame(rgb)
        height, width = rgb.shape[:2]
        notes = {name: self._initialise(state, rgb) for name, state in self._states.items()}
        active = [s for s in self._states.values() if s.snake is not None]
        results: dict[str, ObjectResult] = {}
        starts = [s.snake for s in active]
        if self.params.motion_prediction:
            # Whole pixels: the fit moves points by whole pixels, so a sub-pixel shift could
            # never be taken back, and a residual velocity would never decay (a snake on a
            # still object would creep for ever).
            limit = self.params.search_margin_px / 2
            starts = [s.snake + np.round(np.minimum(np.maximum(s.velocity, -limit), limit))
                      for s in active]
        if active:
            regions = [Region.around(s, self.params.search_margin_px, rgb.shape) for s in starts]
            maps = compute_feature_maps(
                rgb, regions, [s.colour for s in active], self.params.greedy.window,
                self.params.edge_blur_sigma, self.params.mask_closing_px,
            )
            fit = fit_snakes(starts, maps, self.params.greedy, (width, height))
            for index, state in enumerate(active):
                results[state.spec.name] = self._judge(
                    state, rgb, fit.snakes[index], maps, index,
                    int(fit.iterations[index]), int(fit.points_moved[index]),
                    float(fit.energy[index]), notes[state.spec.name],
                )
            if self.params.subpixel_outline:
                self._refine(results, rgb, [s.spec.name for s in active], maps)
        return [
            results.get(name) or ObjectResult(name, None, TrackLevel.ERROR, state.lost_reason)
            for name, state in self._states.items()
        ]

    def _refine(self, results: dict[str, ObjectResult], rgb: np.ndarray, names: list[str],
                maps: FeatureMaps) -> None:
        """Give every tracked object its sub-pixel outline (all in one batch)."""
        sagitta = self.params.outline_max_sagitta_px
        chosen = [(i, n) for i, n in enumerate(names) if results[n].polygon is not None]
        outlines = [results[n].polygon for _, n in chosen]
        if sagitta > 0:
            outlines = [split_curved_segments(outline, sagitta) for outline in outlines]
        refined = refine_outlines(
            rgb, outlines, [maps.masks[i] for i, _ in chosen],
            [(maps.regions[i].x0, maps.regions[i].y0) for i, _ in chosen])
        for (_, name), outline in zip(chosen, refined, strict=True):
            results[name] = replace(results[name], polygon=outline)

    def _judge(
        self, state: _ObjectState, rgb: np.ndarray, snake: Points, maps: FeatureMaps,
        index: int, iterations: int, moved: int, energy: float, note: str | None,
    ) -> ObjectResult:
        params = self.params
        snake = remove_folds(snake, params.greedy.max_turn_degrees)
        if params.resample:
            snake = resample(snake, params.min_segment_px, params.max_segment_px)
        height, width = rgb.shape[:2]
        area = abs(signed_area(snake))
        state.frames_since_start += 1
        if state.frames_since_start <= params.settling_frames:
            state.reference_area = area
        colour_fraction = colour_fraction_inside(snake, maps.masks[index], maps.regions[index])
        # The balloon's own test: a snake on its outline has mixed neighbourhoods (EDGE); one
        # that collapsed inside its object, or drifted off it, has uniform ones. (A scalar
        # index broadcasts: no per-point copies of the region's numbers.)
        share = maps.fraction[maps.flat_index(index, snake)]
        threshold = params.greedy.balloon_threshold
        edge = (share >= 1 - threshold) & (share <= threshold)
        edge_fraction = int(np.count_nonzero(edge)) / len(edge)  # np.mean, without its wrapper
        assessment = assess_track(
            area, state.reference_area, colour_fraction,
            _border_fraction(snake, width, height), params.loss, edge_fraction,
        )
        level, message = assessment.level, assessment.message
        if level == TrackLevel.ERROR:
            if params.auto_reinitialize and self._from_colour(state, rgb):
                snake, level = state.snake, TrackLevel.WARN
                area = state.reference_area
                message = f're-initialised from colour after {message}'
            else:
                state.snake, state.lost_reason = None, message
                return ObjectResult(state.spec.name, None, level, message, iterations, moved,
                                    area, energy, colour_fraction, edge_fraction)
        else:
            rate = params.velocity_smoothing
            previous, state.snake_centre = state.snake_centroid(), centroid(snake)
            state.velocity = (1 - rate) * state.velocity + rate * (state.snake_centre - previous)
            state.snake = snake
            if level == TrackLevel.OK:
                rate = params.reference_area_rate
                state.reference_area += rate * (area - state.reference_area)
        if note:
            message = f'{note}; {message}'
        return ObjectResult(state.spec.name, snake.copy(), level, message, iterations, moved,
                            area, energy, colour_fraction, edge_fraction)


def with_greedy(params: TrackerParameters, **changes) -> TrackerParameters:
    """A copy of ``params`` with some greedy parameters changed."""
    return replace(params, greedy=replace(params.greedy, **changes))


__all__ = [
    'InvalidPolygonError',
    'ObjectResult',
    'ObjectSpec',
    'SnakeTracker',
    'TrackLevel',
    'TrackerParameters',
    'with_greedy',
]
