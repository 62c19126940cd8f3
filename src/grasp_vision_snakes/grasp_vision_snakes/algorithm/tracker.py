"""Tracks one snake per object through a sequence of frames (no ROS here).

Per frame: initialise the objects that ask for it (a polygon given by the user, or the
largest region of the object's colour), fit every snake with the greedy iteration (all
snakes in one batch), resample them, judge each one (tracking, degraded or lost), and give
its outline refined to sub-pixel precision (:mod:`~grasp_vision_snakes.algorithm.subpixel`; the
snake tracked on to the next frame stays on whole pixels, as the greedy iteration wants; where
two outlines nearly touch, their facing sides are refitted across the gap,
:mod:`~grasp_vision_snakes.algorithm.near_contact`). A lost
snake is re-initialised from its colour when ``auto_reinitialize`` is on; otherwise, and when
its colour is nowhere to be seen, it is reported lost and no polygon is given for it.

Each object has an object model (``ObjectSpec.appearance``): the paper's HSV box, or, for real
scenes, colour histograms of the object and its surroundings
(:mod:`~grasp_vision_snakes.algorithm.appearance`). A histogram object is first moved by the motion
measured in the image (:mod:`~grasp_vision_snakes.algorithm.image_motion`), then fitted with a few,
bounded iterations; a leak is pulled back to the motion-scaled reference area, a lost object
is searched for near where it was, and its histograms follow the light on good frames
(docs/snake_algorithm.md, "Real scenes").

Both the ``snake_tracker`` node and ``track_bag`` drive this class: one code path.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from grasp_common.polygons import (
    InvalidPolygonError,
    Points,
    as_polygon,
    centroid,
    object_on_left,
    object_size,
    signed_area,
)
from grasp_vision_snakes.algorithm.appearance import HistogramAppearance
from grasp_vision_snakes.algorithm.colour_model import HsvRange, learn_hsv_range, polygon_mask
from grasp_vision_snakes.algorithm.features import (
    Appearance,
    FeatureMaps,
    Region,
    compute_feature_maps,
    object_mask,
)
from grasp_vision_snakes.algorithm.geometry import remove_folds, resample, split_curved_segments
from grasp_vision_snakes.algorithm.greedy import GreedyParameters
from grasp_vision_snakes.algorithm.greedy_backend import fit_snakes, near_contact_kernels_for
from grasp_vision_snakes.algorithm.image_motion import (
    MotionParameters,
    estimate_motion,
    mean_shift,
    to_gray,
)
from grasp_vision_snakes.algorithm.initialisation import polygon_from_colour, polygon_from_posterior
from grasp_vision_snakes.algorithm.near_contact import GapMemory, refine_near_contact
from grasp_vision_snakes.algorithm.subpixel import refine_outlines
from grasp_vision_snakes.algorithm.track_status import LossThresholds, TrackLevel, assess_track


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
    # Refit the sides of two outlines that nearly touch across their gap (near_contact.py).
    near_contact_fit: bool = True
    # Points are added to the published (refined) outline where it bends, until no chord is
    # further than this from the curve (8 px chords cut a fingertip of radius 16 px by 0.5 px).
    # 0: the snake's own points only.
    outline_max_sagitta_px: float = 0.1
    # The histogram appearance (appearance.py) and what comes with it
    image_motion: bool = True  # move each histogram snake by its measured motion first
    motion: MotionParameters = field(default_factory=MotionParameters)
    appearance_update_rate: float = 0.05  # how fast the histograms follow the light, a frame
    max_growth: float = 1.25  # area beyond this × the (motion-scaled) reference: a leak
    histogram_max_iterations: int = 6  # the fit of a histogram snake (after its motion)
    appearance_update_interval: int = 4  # frames between two updates of the histograms
    max_snake_points: int = 64  # a histogram snake has at most about this many points
    max_deformation: float = 0.05  # a point moves at most this × the object's size a frame
    search_radius_factor: float = 2.0  # a lost object is searched this × its size around


APPEARANCES = ('hsv_box', 'histogram')


@dataclass(frozen=True)
class ObjectSpec:
    """An object to track: a name, and an initial polygon and/or a colour range."""

    name: str
    polygon: Points | None = None
    colour: HsvRange | None = None
    appearance: str = 'auto'  # 'histogram', 'hsv_box' (the paper's), or 'auto'

    def __post_init__(self):
        if self.appearance not in (*APPEARANCES, 'auto'):
            raise ValueError(f'object {self.name!r}: appearance must be one of '
                             f'{", ".join(APPEARANCES)} or auto, got {self.appearance!r}')

    @property
    def model_kind(self) -> str:
        """The appearance this object is tracked with. ``auto``: the HSV box when a colour
        range is given (the user has said what colour the object is: the paper's uniformly
        coloured objects, the simulator's), otherwise histograms learned on the first frame
        (a real object given by its outline)."""
        if self.appearance != 'auto':
            return self.appearance
        return 'hsv_box' if self.colour is not None else 'histogram'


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
    band_fraction: float = 0.0  # histogram: share of object-like pixels just outside it
    appearance: str = ''  # the object model it was tracked with: 'histogram' or 'hsv_box'


@dataclass(frozen=True)
class _Claim:
    """An object's claim on the pixels of its region (:meth:`SnakeTracker._claim`)."""

    region: Region
    crop: np.ndarray  # the frame's pixels of the region
    inside: np.ndarray  # uint8, 255 inside the object's snake
    strength: np.ndarray  # uint8: its posterior, colour mask or inside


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
    model: HistogramAppearance | None = None  # the histogram appearance, once learned
    last_seen: Points | None = None  # the last snake before the object was lost
    leaking: bool = False  # the last frame's snake was pulled back

    @property
    def uses_histogram(self) -> bool:
        return self.spec.model_kind == 'histogram'

    def appearance(self) -> Appearance:
        """What the feature maps test pixels against."""
        appearance = self.model if self.uses_histogram and self.model is not None else self.colour
        assert appearance is not None, 'a tracked object has a colour range or a model'
        return appearance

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
        self.leaking = False

    def snake_centroid(self) -> np.ndarray:
        """centroid(snake), computed once per snake (the previous frame's judge has it)."""
        if self.snake_centre is None:
            assert self.snake is not None, 'only a tracked object has a centroid'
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


def _bounded_deformation(snake: Points, start: Points, share: float) -> Points:
    """``snake`` with no point further than ``share`` × the object's size (√ of its bounding
    box's area, at least 2 px) from where it started the fit: the image motion moves the
    whole object, the fit only adjusts its outline."""
    limit = max(2.0, share * object_size(start))
    moves = snake - start
    length = np.sqrt((moves * moves).sum(axis=1))
    if not (length > limit).any():
        return snake
    scale = np.minimum(1.0, limit / np.maximum(length, 1e-9))
    return np.round(start + moves * scale[:, None])


def band_fraction_outside(polygon: Points, mask: np.ndarray, region: Region,
                          width_px: int) -> float:
    """Share of the pixels in a band ``width_px`` wide just outside ``polygon`` that the
    object mask accepts: high when the surroundings look like the object (the snake may
    have shrunk inside it, or its colours do not tell it from the background there)."""
    inside = polygon_mask(mask.shape, polygon, (region.x0, region.y0))
    kernel = np.ones((2 * width_px + 1,) * 2, np.uint8)
    band = cv2.subtract(cv2.dilate(inside, kernel), inside)
    total = cv2.countNonZero(band)
    if total == 0:
        return 0.0
    return cv2.countNonZero(cv2.bitwise_and(band, mask, dst=band)) / total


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
        self._previous_gray: np.ndarray | None = None
        self._gap_memory = GapMemory()  # gap colours and the blur, from wide gaps
        self._near_contact_kernels = near_contact_kernels_for(self.params.greedy.kernel)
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
        # The near-contact loops follow the greedy fit's kernel, which may have changed.
        self._near_contact_kernels = near_contact_kernels_for(params.greedy.kernel)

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
        kind = state.spec.model_kind
        state.spec = replace(state.spec, colour=colour)
        if colour is not None:
            state.colour = colour
        if state.spec.model_kind != kind:  # 'auto' follows the colour: learn the new model
            self._relearn(state)

    def set_appearance(self, name: str, appearance: str) -> None:
        """Track ``name`` with another object model from the next frame on: it is learned
        anew around the current snake (or the pending polygon)."""
        if name not in self._states:
            raise KeyError(f'unknown object {name!r}; tracking {self.names}')
        state = self._states[name]
        state.spec = replace(state.spec, appearance=appearance)  # validated by ObjectSpec
        self._relearn(state)

    @staticmethod
    def _relearn(state: _ObjectState) -> None:
        """Learn the object model anew around the current snake (or the pending polygon)."""
        state.model = None
        if state.pending_polygon is None and state.snake is not None:
            state.pending_polygon = state.snake
        elif state.pending_polygon is None and state.snake is None and state.colour is not None:
            state.pending_colour_init = True

    def posterior(self, name: str, rgb: np.ndarray) -> np.ndarray:
        """(H, W) float32 P(object | colour) of ``name``'s histogram model on an RGB image
        (for inspection and debugging). Raises ValueError when ``name`` has no such model."""
        model = self._states[name].model
        if model is None:
            raise ValueError(f'{name!r} has no histogram model (appearance '
                             f'{self.appearance_of(name)}, or not initialised yet)')
        if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 \
                or rgb.shape[2] != 3:
            raise ValueError(f'posterior takes (H, W, 3) uint8 RGB, got '
                             f'{getattr(rgb, "dtype", type(rgb))} {getattr(rgb, "shape", "")}')
        return model.posterior(np.ascontiguousarray(rgb)) / 255.0

    def appearance_of(self, name: str) -> str:
        """The object model ``name`` is tracked with: 'histogram' or 'hsv_box'."""
        return self._states[name].spec.model_kind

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
            try:
                if state.spec.colour is None and not state.uses_histogram:
                    state.colour = learn_hsv_range(rgb, polygon)
                if state.uses_histogram:
                    state.model = HistogramAppearance.learn(
                        rgb, polygon, self.params.search_margin_px,
                        self._claimed_by_others(state, rgb))
            except ValueError as error:
                state.snake, state.lost_reason = None, f'cannot learn colour: {error}'
                return None
            state.start(polygon)
            return 'initialised from polygon'
        if state.pending_colour_init:
            state.pending_colour_init = False
            return 'initialised from colour' if self._from_colour(state, rgb) else None
        if state.snake is None and self.params.auto_reinitialize:
            if state.uses_histogram and state.model is not None and state.last_seen is not None:
                return 'found again' if self._search(state, rgb) else None
            if state.colour is not None:
                return 'initialised from colour' if self._from_colour(state, rgb) else None
        return None

    def _from_colour(self, state: _ObjectState, rgb: np.ndarray) -> bool:
        assert state.colour is not None, 'only an object with a colour range is found by it'
        polygon = polygon_from_colour(
            rgb, state.colour, self.params.point_spacing_px, self.params.loss.min_area_px
        )
        if polygon is None:
            state.snake, state.lost_reason = None, 'lost: its colour is nowhere in the image'
            return False
        if state.uses_histogram:
            try:
                state.model = HistogramAppearance.learn(rgb, polygon,
                                                        self.params.search_margin_px)
            except ValueError as error:
                state.snake, state.lost_reason = None, f'cannot learn colour: {error}'
                return False
        state.start(polygon)
        return True

    def _search(self, state: _ObjectState, rgb: np.ndarray) -> bool:
        """Look for a lost histogram object near where it was last seen, on its posterior."""
        assert state.model is not None and state.last_seen is not None, \
            'searched for only with a model and where it was last seen'
        polygon = polygon_from_posterior(
            rgb, state.model, state.last_seen, self.params.search_radius_factor,
            self.params.point_spacing_px, self.params.loss.min_area_px, state.reference_area)
        if polygon is None:
            state.lost_reason = 'lost: nothing like it near where it was last seen'
            return False
        reference = state.reference_area
        state.start(polygon)
        state.reference_area = reference or state.reference_area
        return True

    def _claimed_by_others(self, state: _ObjectState, rgb: np.ndarray,
                           claims: dict[str, _Claim] | None = None) -> np.ndarray | None:
        """uint8 mask (whole frame, 255 = claimed) of the pixels inside another object's snake
        that the other object's model claims more strongly than this one's: a finger in front
        of a bolt keeps its pixels although the bolt's outline surrounds them, and the bolt's
        snake and model leave them alone. None when there is no other snake.

        The other's claim is its posterior (histogram) or its colour mask (HSV box); this
        object's is its posterior, or one half before it has a model. ``claims``: each
        object's own claim on its region, made once a frame for every object that asks
        (:meth:`_claim`; made here when not given).
        """
        others = [s for s in self._states.values() if s is not state and s.snake is not None]
        if not others:
            return None
        claimed = np.zeros(rgb.shape[:2], np.uint8)
        for other in others:
            claim = claims[other.spec.name] if claims is not None and other.spec.name in claims \
                else self._claim(other, rgb)
            region = claim.region
            own_claim = state.model.posterior(claim.crop) if state.model is not None else 127
            # OpenCV takes the scalar 127; its stubs want an array.
            stronger = cv2.compare(claim.strength, own_claim, cv2.CMP_GT)  # type: ignore[arg-type]
            target = claimed[region.y0:region.y1, region.x0:region.x1]
            cv2.bitwise_or(target, cv2.bitwise_and(claim.inside, stronger), dst=target)
        return claimed

    @staticmethod
    def _claim(other: _ObjectState, rgb: np.ndarray) -> _Claim:
        """What ``other`` claims of its own region: its posterior (or colour mask, or the
        inside of its snake), the same for every object it is compared with this frame."""
        assert other.snake is not None, 'only an object with a snake claims pixels'
        region = Region.around(other.snake, 1, rgb.shape)
        crop = np.ascontiguousarray(rgb[region.y0:region.y1, region.x0:region.x1])
        inside = polygon_mask(crop.shape[:2], other.snake, (region.x0, region.y0))
        strength = other.model.posterior(crop) if other.model is not None else \
            object_mask(crop, other.colour) if other.colour is not None else inside
        return _Claim(region, crop, inside, strength)

    def _segment_range(self, state: _ObjectState, snake: Points) -> tuple[float, float]:
        """Shortest and longest segment of a resampled snake. A histogram snake keeps to at
        most ``max_snake_points`` points: on a large real object the outline is not
        known to a pixel anyway, and the fit's cost grows with the points."""
        low, high = self.params.min_segment_px, self.params.max_segment_px
        if state.uses_histogram:
            steps = np.diff(snake, axis=0, append=snake[:1])
            perimeter = float(np.sqrt((steps * steps).sum(axis=1)).sum())
            # Segments between half the longest and the longest: perimeter / longest to
            # twice that many points.
            longest = 2 * perimeter / self.params.max_snake_points
            if longest > high:
                return max(low, longest / 2), longest
        return low, high

    def _start_of(self, state: _ObjectState, rgb: np.ndarray, gray: np.ndarray | None,
                  others: np.ndarray | None, just_started: bool) -> Points:
        """Where this frame's fit starts: the snake moved by the motion measured in the image
        (``gray`` given: Lucas–Kanade, else mean shift on the posterior), or by its velocity
        (a prediction), or where it was."""
        params = self.params
        assert state.snake is not None, 'only a tracked object starts a fit'
        if gray is not None and self._previous_gray is not None and not just_started:
            estimate = estimate_motion(self._previous_gray, gray, state.snake, params.motion,
                                       others)
            if estimate is not None:
                moved = np.round(estimate.apply(state.snake))
                try:
                    moved = remove_folds(moved, params.greedy.max_turn_degrees)
                    return resample(moved, *self._segment_range(state, moved))
                except InvalidPolygonError:
                    pass
        predicted = state.snake
        if params.motion_prediction:
            # Whole pixels: the fit moves points by whole pixels, so a sub-pixel shift could
            # never be taken back, and a residual velocity would never decay (a snake on a
            # still object would creep for ever).
            limit = params.search_margin_px / 2
            predicted = state.snake + np.round(np.minimum(np.maximum(state.velocity, -limit),
                                                          limit))
        if gray is not None and state.model is not None and not just_started:
            shift = self._posterior_shift(state, rgb, predicted, others)
            if shift is not None:
                return predicted + np.round(shift)
        return predicted

    def _posterior_shift(self, state: _ObjectState, rgb: np.ndarray, predicted: Points,
                         others: np.ndarray | None) -> np.ndarray | None:
        """Mean shift of the snake's bounding box on its posterior (image_motion.mean_shift),
        where Lucas–Kanade found nothing to follow."""
        assert state.model is not None, 'called for an object with a histogram model'
        low, high = predicted.min(axis=0), predicted.max(axis=0)
        reach = int(self.params.search_margin_px + (high - low).max() / 2)
        region = Region.around(predicted, reach, rgb.shape)
        posterior = state.model.posterior(
            np.ascontiguousarray(rgb[region.y0:region.y1, region.x0:region.x1]))
        if others is not None:
            posterior[others[region.y0:region.y1, region.x0:region.x1] > 0] = 0
        box = (int(np.floor(low[0])) - region.x0, int(np.floor(low[1])) - region.y0,
               int(np.ceil(high[0] - low[0])) + 1, int(np.ceil(high[1] - low[1])) + 1)
        shift = mean_shift(posterior, box, min_mass=0.3 * self._fill(predicted, box))
        if shift is None or np.abs(shift).max() > reach:
            return None
        return shift

    @staticmethod
    def _fill(polygon: Points, box: tuple[int, int, int, int]) -> float:
        """Share of its bounding box that the polygon covers."""
        return min(1.0, abs(signed_area(polygon)) / max(box[2] * box[3], 1))

    def process(self, rgb: np.ndarray) -> list[ObjectResult]:
        """Track every object in ``rgb`` ((H, W, 3) uint8); one result per object, in order."""
        rgb = _validated_frame(rgb)
        height, width = rgb.shape[:2]
        notes = {name: self._initialise(state, rgb) for name, state in self._states.items()}
        active = [s for s in self._states.values() if s.snake is not None]
        results: dict[str, ObjectResult] = {}
        histogram = [s for s in active if s.uses_histogram]
        gray = to_gray(rgb) if histogram and self.params.image_motion else None
        # Each object's claim on its region once a frame, for the histogram objects it is
        # another object to (it was made for every pair: twice as many posteriors).
        claims = {s.spec.name: self._claim(s, rgb) for s in active
                  if any(h is not s for h in histogram)}
        others = [self._claimed_by_others(s, rgb, claims) if s.uses_histogram else None
                  for s in active]
        starts = [self._start_of(s, rgb, gray if s.uses_histogram else None, claimed,
                                 notes[s.spec.name] is not None)
                  for s, claimed in zip(active, others, strict=True)]
        if active:
            regions = [Region.around(s, self.params.search_margin_px, rgb.shape) for s in starts]
            maps = compute_feature_maps(
                rgb, regions, [s.appearance() for s in active], self.params.greedy.window,
                self.params.edge_blur_sigma, self.params.mask_closing_px,
                others,
            )
            caps = None
            if histogram and \
                    self.params.histogram_max_iterations != self.params.greedy.max_iterations:
                # While a snake settles onto its outline (a rough hand-drawn polygon) it
                # gets the full fit.
                caps = [self.params.histogram_max_iterations
                        if s.uses_histogram and s.frames_since_start >= self.params.settling_frames
                        else self.params.greedy.max_iterations for s in active]
            fit = fit_snakes(starts, maps, self.params.greedy, (width, height), caps)
            for index, state in enumerate(active):
                results[state.spec.name] = self._judge(
                    state, rgb, fit.snakes[index], maps, index,
                    int(fit.iterations[index]), int(fit.points_moved[index]),
                    float(fit.energy[index]), notes[state.spec.name], starts[index],
                )
            if self.params.subpixel_outline:
                self._refine(results, rgb, [s.spec.name for s in active], maps)
            interval = max(1, self.params.appearance_update_interval)
            for state, claimed in zip(active, others, strict=True):
                if state.uses_histogram and state.snake is not None \
                        and results[state.spec.name].level == TrackLevel.OK \
                        and state.frames_since_start % interval == 0:
                    assert state.model is not None, 'a tracked histogram object has its model'
                    state.model = state.model.updated(
                        rgb, state.snake, min(1.0, self.params.appearance_update_rate * interval),
                        self.params.search_margin_px, claimed)
        self._previous_gray = gray
        return [
            results.get(name) or ObjectResult(name, None, TrackLevel.ERROR, state.lost_reason)
            for name, state in self._states.items()
        ]

    def _refine(self, results: dict[str, ObjectResult], rgb: np.ndarray, names: list[str],
                maps: FeatureMaps) -> None:
        """Give every tracked object its sub-pixel outline (all in one batch)."""
        sagitta = self.params.outline_max_sagitta_px
        chosen = [(i, n, polygon) for i, n in enumerate(names)
                  if (polygon := results[n].polygon) is not None]
        outlines = [polygon for _, _, polygon in chosen]
        if sagitta > 0:
            outlines = [split_curved_segments(outline, sagitta) for outline in outlines]
        refined = refine_outlines(
            rgb, outlines, [maps.masks[i] for i, _, _ in chosen],
            [(maps.regions[i].x0, maps.regions[i].y0) for i, _, _ in chosen])
        if self.params.near_contact_fit and len(refined) > 1:
            refined = refine_near_contact(
                rgb, refined, [name for _, name, _ in chosen], self._gap_memory,
                self._near_contact_kernels)
        for (_, name, _), outline in zip(chosen, refined, strict=True):
            results[name] = replace(results[name], polygon=outline)

    def _judge(
        self, state: _ObjectState, rgb: np.ndarray, snake: Points, maps: FeatureMaps,
        index: int, iterations: int, moved: int, energy: float, note: str | None,
        start: Points,
    ) -> ObjectResult:
        params = self.params
        assert state.snake is not None, 'only a tracked object is judged'
        if state.uses_histogram and state.frames_since_start >= params.settling_frames:
            snake = _bounded_deformation(snake, start, params.max_deformation)
        snake = remove_folds(snake, params.greedy.max_turn_degrees)
        if params.resample:
            snake = resample(snake, *self._segment_range(state, snake))
        height, width = rgb.shape[:2]
        area = abs(signed_area(snake))
        pulled_back = None
        if state.uses_histogram and state.frames_since_start >= params.settling_frames:
            # The object's own motion scales its reference area (an object coming closer
            # grows); more growth than that is a leak: the snake is pulled back to the
            # reference size around its centre, never left to grow.
            # (Not while a leak is being pulled back: corners on what the snake leaked onto
            # would make the leak look like growth.)
            start_area = abs(signed_area(start))
            previous_area = abs(signed_area(state.snake))
            if previous_area > 0 and not state.leaking:
                state.reference_area *= start_area / previous_area
            limit = params.max_growth * max(state.reference_area, params.loss.min_area_px)
            state.leaking = area > limit
            if state.leaking:
                pulled_back = (f'pulled back: the area grew to {area / state.reference_area:.2f}× '
                               'its reference')
                middle = centroid(snake)
                snake = middle + (snake - middle) * np.sqrt(limit / area)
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
        band_fraction = 0.0
        if state.uses_histogram:
            band_width = max(3, int(object_size(snake) / 8))
            band_fraction = band_fraction_outside(snake, maps.masks[index], maps.regions[index],
                                                  min(band_width, params.search_margin_px))
        assessment = assess_track(
            area, state.reference_area, colour_fraction,
            _border_fraction(snake, width, height), params.loss, edge_fraction, band_fraction,
        )
        level, message = assessment.level, assessment.message
        if pulled_back is not None and level != TrackLevel.ERROR:
            message = pulled_back if level == TrackLevel.OK else f'{pulled_back}; {message}'
            level = TrackLevel.WARN
        if level == TrackLevel.ERROR:
            # Lost: a histogram object is searched for near where it was, an HSV one
            # wherever its colour is.
            if state.uses_histogram:
                state.last_seen, how = state.snake, 'searched again'
                found = params.auto_reinitialize and state.model is not None and \
                    self._search(state, rgb)
            else:
                how = 're-initialised from colour'
                found = params.auto_reinitialize and self._from_colour(state, rgb)
            if found:
                snake, level = state.snake, TrackLevel.WARN
                area = state.reference_area
                message = f'{how} after {message}'
            else:
                state.snake, state.lost_reason = None, message
                return ObjectResult(state.spec.name, None, level, message, iterations, moved,
                                    area, energy, colour_fraction, edge_fraction, band_fraction,
                                    state.spec.model_kind)
        else:
            rate = params.velocity_smoothing
            previous, state.snake_centre = state.snake_centroid(), centroid(snake)
            state.velocity = (1 - rate) * state.velocity + rate * (state.snake_centre - previous)
            state.snake = snake
            # A good frame's area teaches the reference; so does a pulled-back one that is
            # good otherwise (its surroundings do not look like the object: nothing to leak
            # onto), or a reference that shrank by mistake (a wrong motion scale) would hold
            # the snake pulled back for ever.
            if level == TrackLevel.OK or (pulled_back is not None
                                          and assessment.level == TrackLevel.OK):
                rate = params.reference_area_rate
                state.reference_area += rate * (area - state.reference_area)
        if note:
            message = f'{note}; {message}'
        return ObjectResult(state.spec.name, snake.copy(), level, message, iterations, moved,
                            area, energy, colour_fraction, edge_fraction, band_fraction,
                            state.spec.model_kind)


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
