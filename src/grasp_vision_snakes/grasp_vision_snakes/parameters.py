"""The tracker's tunable parameters: one table for the node, ``track_bag`` and the docs.

Each entry names the ROS parameter, the field of :class:`TrackerParameters` it sets (whose
default it takes), a description and its valid range. The node declares them, with its own
and the per-object ones, through :mod:`grasp_runtime.node_parameters`; ``track_bag`` reads
the same names from a ``snake_tracker: ros__parameters:`` YAML file. No ROS here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from grasp_common.contact_pairs import valid_object_name
from grasp_common.polygon_wire import DEFAULT_MAX_POLYGON_POINTS
from grasp_common.polygons import as_polygon
from grasp_runtime.parameter_spec import (
    ParameterSpec,
    build_config,
    check_values,
    config_values,
    field_parameter,
)
from grasp_runtime.priority import priority_specs
from grasp_vision_snakes.algorithm.colour_model import HsvRange
from grasp_vision_snakes.algorithm.greedy import KERNELS
from grasp_vision_snakes.algorithm.tracker import APPEARANCES, ObjectSpec, TrackerParameters

#: What ``<object>.appearance`` may be.
APPEARANCE_CHOICES = ('auto', *APPEARANCES)

#: The node's own parameters (``objects`` first: it says which per-object ones exist).
OBJECTS = ParameterSpec('objects', [], 'names of the objects to track, one snake each',
                        kind='str_list', read_only=True)
NODE_SPECS: tuple[ParameterSpec, ...] = (
    *priority_specs(-10),
    ParameterSpec('image_transport', 'raw', 'raw: sensor_msgs/Image on camera/image_raw; '
                  'compressed: CompressedImage on camera/image_raw/compressed',
                  read_only=True, choices=('raw', 'compressed')),
    ParameterSpec('publish_debug_image', True, 'draw the snakes on the frame and publish it '
                  'on snakes/debug_image (only while someone subscribes)'),
    ParameterSpec('publish_contacts', False, 'also measure the contact distances of each '
                  'frame and publish them on contacts (as contact_monitor does, one hop '
                  'fewer: then start no contact_monitor, a graph has one publisher of '
                  'contacts)', read_only=True),
    ParameterSpec('pairs', [], 'with publish_contacts: the pairs "a|b" to measure; empty: '
                  'every pair of the objects', kind='str_list', read_only=True),
    ParameterSpec('max_polygon_points', DEFAULT_MAX_POLYGON_POINTS, 'a <object>.polygon or '
                  'snakes/<object>/init polygon with more points is refused (the topic\'s '
                  'dropped unread, counted, one warning per 5 s)', 3, 1_000_000),
)


def object_parameter_specs(name: str) -> tuple[ParameterSpec, ...]:
    """``<name>.polygon``, ``<name>.color_range`` and ``<name>.appearance`` of one object."""
    return (
        ParameterSpec(f'{name}.polygon', None, 'initial polygon in pixels on the first frame, '
                      'flat [x0, y0, ...]', kind='any'),
        ParameterSpec(f'{name}.color_range', None, 'object colour, OpenCV HSV [h_lo, s_lo, '
                      'v_lo, h_hi, s_hi, v_hi] (H 0..179, wraps when h_lo > h_hi); learned '
                      'inside the polygon if not given', kind='any'),
        ParameterSpec(f'{name}.appearance', 'auto', 'object model: histogram (colour '
                      'histograms of the object and its surroundings, for real scenes), '
                      "hsv_box (the paper's colour box), or auto (hsv_box when color_range "
                      'is given, else histogram)', choices=APPEARANCE_CHOICES),
    )


def _tuning(name: str, group: str, description: str, low: float | None = None,
            high: float | None = None, **options: Any) -> ParameterSpec:
    """A tuning parameter: ``name`` sets field ``name`` (``loss.x``: field ``x`` of the loss
    thresholds) of ``group`` in :class:`TrackerParameters`, whose default it takes.
    ``options``: the rest of :class:`ParameterSpec` (``choices``)."""
    field = name.removeprefix('loss.')
    path = field if group == 'tracker' else f'{group}.{field}'
    return field_parameter(TrackerParameters, path, description, low, high, name=name,
                           **options)


SPECS: tuple[ParameterSpec, ...] = (
    _tuning('alpha', 'greedy', 'weight of E_cont, continuity (paper: 1.0)', 0.0, 100.0),
    _tuning('beta', 'greedy', 'weight of E_curv, curvature (paper: 1.0)', 0.0, 100.0),
    _tuning('gamma', 'greedy', 'weight of E_image, edge strength (paper: 1.1)', 0.0, 100.0),
    _tuning('delta', 'greedy', 'weight of E_balloon, colour balloon (paper: 1.0)',
                  0.0, 100.0),
    _tuning('window', 'greedy', 'search window of each point, window × window pixels, '
                  'odd (paper: 5)', 3, 15),
    _tuning('balloon_threshold', 'greedy', 'ε: share of object-coloured pixels that '
                  'makes a neighbourhood INSIDE (1 − ε: OUTSIDE) (paper: 0.9)', 0.5, 1.0),
    _tuning('max_iterations', 'greedy', 'greedy iterations per frame at most (paper: 20)',
                  1, 200),
    _tuning('min_energy_gain', 'greedy', 'a point moves only when that lowers its '
                  'energy by more than this (stops noise-driven swinging)', 0.0, 2.0),
    _tuning('continuity_floor', 'greedy', 'floor (px) on max − min of E_cont over a '
                  'window when normalising', 1e-6, 100.0),
    _tuning('curvature_floor', 'greedy', 'floor on max − min of E_curv over a window '
                  'when normalising', 1e-6, 4.0),
    _tuning('image_floor', 'greedy', 'floor on max − min of the edge strength over a '
                  'window when normalising (edge units: Sobel |dx|+|dy| of 8-bit images)',
                  1e-6, 2040.0),
    _tuning('corner_relaxation', 'greedy', 'β = 0 at sharp corners on strong edges '
                  '(Williams & Shah)'),
    _tuning('corner_curvature', 'greedy', 'E_curv above which a local maximum is a '
                  'corner (1.0: a 60° turn)', 0.0, 4.0),
    _tuning('corner_edge', 'greedy', 'edge strength a corner must lie on', 0.0, 2040.0),
    _tuning('min_spacing', 'greedy', 'px: neighbouring points closer than this '
                  'coincide (the move is refused)', 0.0, 10.0),
    _tuning('max_turn_degrees', 'greedy', 'a move that makes the contour turn back by '
                  'more than this is refused (folds)', 90.0, 180.0),
    _tuning('kernel', 'greedy', 'what runs the greedy fit: numba (the compiled kernel), '
                  'numpy (the reference), or auto (numba when it imports and compiles, else '
                  'numpy, said once in the log); the same snakes either way', choices=KERNELS),
    _tuning('search_margin_px', 'tracker', 'px around each snake in which image '
                  'features are computed', 4, 200),
    _tuning('edge_blur_sigma', 'tracker', 'Gaussian blur (px) before the Sobel gradient',
                  0.0, 5.0),
    _tuning('mask_closing_px', 'tracker', 'closes holes (specular spots) in the colour '
                  'mask, px', 0, 20),
    _tuning('resample', 'tracker', 'insert and remove points to keep segment lengths '
                  'within [min_segment_px, max_segment_px]'),
    _tuning('min_segment_px', 'tracker', 'shortest segment kept by resampling, px',
                  0.5, 100.0),
    _tuning('max_segment_px', 'tracker', 'longest segment kept by resampling, px '
                  '(at least 2 × min_segment_px)', 1.0, 200.0),
    _tuning('point_spacing_px', 'tracker', 'point spacing of snakes initialised from '
                  'colour, px', 1.0, 100.0),
    _tuning('auto_reinitialize', 'tracker', 're-initialise a lost snake from its colour'),
    _tuning('motion_prediction', 'tracker', "start each frame's fit shifted by the "
                  "object's velocity (beyond the paper)"),
    _tuning('velocity_smoothing', 'tracker', 'weight of the newest displacement in the '
                  'velocity estimate', 0.0, 1.0),
    _tuning('subpixel_outline', 'tracker', 'publish each outline refined onto the edge '
                  'to a fraction of a pixel (beyond the paper); tracking stays on whole pixels'),
    _tuning('near_contact_fit', 'tracker', 'refit the sides of two outlines that nearly '
                  'touch across the gap between them, both edges at once, with the camera\'s blur '
                  'and the gap\'s colour measured where it was wide (beyond the paper)'),
    _tuning('outline_max_sagitta_px', 'tracker', 'points are added to the refined '
                  'outline where it bends, until no chord is further than this from the curve '
                  '(0 = none added), px', 0.0, 10.0),
    _tuning('reference_area_rate', 'tracker', 'how fast the reference area (for '
                  'collapse detection) follows a good track', 0.0, 1.0),
    _tuning('settling_frames', 'tracker', 'frames after an initialisation during which '
                  'the reference area is the snake\'s own (it settles onto the outline)', 0, 1000),
    _tuning('image_motion', 'tracker', 'histogram objects: move each snake by the motion '
                  'measured in the image (Lucas-Kanade and a similarity, or mean shift on the '
                  'posterior) before the fit'),
    _tuning('appearance_update_rate', 'tracker', 'histogram objects: how fast the colour '
                  'histograms follow slow changes of light, per frame (0: never)', 0.0, 1.0),
    _tuning('appearance_update_interval', 'tracker', 'histogram objects: frames between '
                  'two updates of the histograms', 1, 1000),
    _tuning('max_growth', 'tracker', 'histogram objects: an area beyond this × the '
                  'reference area (scaled by the measured motion) is a leak, pulled back',
                  1.0, 100.0),
    _tuning('max_deformation', 'tracker', 'histogram objects: a point moves at most this '
                  "× the object's size in one frame's fit (after the motion step)", 0.0, 10.0),
    _tuning('histogram_max_iterations', 'tracker', 'histogram objects: greedy iterations '
                  'per frame at most, once settled', 1, 200),
    _tuning('max_snake_points', 'tracker', 'histogram objects: about this many points '
                  'at most (longer segments on large objects)', 8, 1000),
    _tuning('search_radius_factor', 'tracker', 'histogram objects: a lost object is '
                  'searched for within this × its size of where it was last seen', 0.0, 20.0),
    _tuning('loss.min_area_px', 'loss', 'a snake smaller than this (px²) is lost',
                  0.0, 1e7),
    _tuning('loss.collapse_ratio', 'loss', 'lost when the area falls below this share '
                  'of the reference area', 0.0, 1.0),
    _tuning('loss.growth_warn_ratio', 'loss', 'degraded when the area changes by more '
                  'than this factor', 1.0, 100.0),
    _tuning('loss.lost_colour_fraction', 'loss', 'lost when less than this share of '
                  'the inside has the object colour', 0.0, 1.0),
    _tuning('loss.warn_colour_fraction', 'loss', 'degraded below this share', 0.0, 1.0),
    _tuning('loss.warn_edge_fraction', 'loss', 'degraded when less than this share of '
                  'the points have a mixed (edge) neighbourhood', 0.0, 1.0),
    _tuning('loss.warn_band_fraction', 'loss', 'histogram objects: degraded when more '
                  'than this share of the band just outside the snake looks like the object',
                  0.0, 1.0),
    _tuning('loss.lost_border_fraction', 'loss', 'lost when more than this share of the '
                  'points lie on the image border', 0.0, 1.0),
)
SPEC_BY_NAME = {spec.name: spec for spec in SPECS}


def validate(values: Mapping[str, Any]) -> list[str]:
    """Every problem with ``values`` (unknown names, bad types, out of range)."""
    problems = [p.replace('unknown parameter', 'unknown tracker parameter')
                for p in check_values(SPECS, values, unknown=True)]
    window = values.get('window')
    if isinstance(window, (int, float)) and not isinstance(window, bool) \
            and float(window).is_integer() and int(window) % 2 == 0:
        problems.append(f'window must be odd (a window × window neighbourhood), got {window}')
    return problems


def tracker_parameters(
    values: Mapping[str, Any], base: TrackerParameters | None = None
) -> TrackerParameters:
    """``base`` (defaults) with ``values`` applied; raises ValueError listing every problem."""
    problems = validate(values)
    if problems:
        raise ValueError('; '.join(problems))
    params = build_config(TrackerParameters, SPECS, values, base)
    if params.max_segment_px < 2 * params.min_segment_px:
        problems.append(
            f'max_segment_px ({params.max_segment_px}) must be at least 2 × min_segment_px '
            f'({params.min_segment_px})'
        )
    if 0 < params.outline_max_sagitta_px < 0.01:
        problems.append(f'outline_max_sagitta_px ({params.outline_max_sagitta_px}) must be 0 '
                        '(no points added) or at least 0.01 px')
    if params.loss.warn_colour_fraction < params.loss.lost_colour_fraction:
        problems.append('loss.warn_colour_fraction must not be below loss.lost_colour_fraction')
    if problems:
        raise ValueError('; '.join(problems))
    return params


def parameter_values(params: TrackerParameters) -> dict[str, Any]:
    """The ROS parameter values of ``params`` (the inverse of :func:`tracker_parameters`)."""
    return config_values(SPECS, params)


def object_spec(name: str, polygon: Any = None, color_range: Any = None,
                appearance: Any = None,
                max_points: int = DEFAULT_MAX_POLYGON_POINTS) -> ObjectSpec:
    """An object from its parameters: ``<name>.polygon`` (flat [x0, y0, ...] or [[x, y], ...],
    at most ``max_points`` points) and/or ``<name>.color_range`` ([h_lo, s_lo, v_lo, h_hi,
    s_hi, v_hi], OpenCV HSV), and ``<name>.appearance`` (``auto``, ``histogram`` or
    ``hsv_box``; see ObjectSpec).

    Empty values count as not given. Raises ValueError naming the object and the problem.
    """
    if not valid_object_name(name):
        raise ValueError(f'object name {name!r} must be non-empty, without "/" or "|"')
    polygon = None if polygon is None or len(polygon) == 0 else polygon
    color_range = None if color_range is None or len(color_range) == 0 else color_range
    count = _point_count(polygon)  # refused before any geometry
    if count > max_points:
        raise ValueError(f'object {name!r}: {name}.polygon has {count} points, more than '
                         f'max_polygon_points {max_points}')
    try:
        points = None if polygon is None else as_polygon(polygon)
        colour = None if color_range is None else HsvRange.from_list(color_range)
    except (TypeError, ValueError) as error:
        raise ValueError(f'object {name!r}: {error}') from None
    if points is None and colour is None:
        raise ValueError(f'object {name!r} needs {name}.polygon and/or {name}.color_range')
    appearance = 'auto' if appearance is None or appearance == '' else appearance
    if appearance not in APPEARANCE_CHOICES:
        raise ValueError(f'object {name!r}: {name}.appearance must be one of '
                         f'{", ".join(APPEARANCE_CHOICES)}, got {appearance!r}')
    return ObjectSpec(name, points, colour, appearance)


def _point_count(polygon: Any) -> int:
    """The points of [[x, y], ...] or flat [x0, y0, ...] (0 for None or what is neither)."""
    if polygon is None or not hasattr(polygon, '__len__') or isinstance(polygon, str):
        return 0
    nested = len(polygon) > 0 and hasattr(polygon[0], '__len__')
    return len(polygon) if nested else len(polygon) // 2
