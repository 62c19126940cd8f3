"""Is a snake still on its object? Loss detection instead of silent drift.

Three signs that a snake has lost its object, each with its own threshold: the area
collapses (or the snake degenerates), the snake is pushed against the image border (the
object leaves the image), or what the snake encloses no longer has the object's colour.
Signs that it is degraded: less of the inside has the colour, the area changed a lot, few
of its points sit on an edge (neighbourhoods neither all object nor all background: a snake
shrunk inside its object, or strayed off it, has uniform ones), or, with the histogram
appearance, much of the band just outside it looks like the object.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class TrackLevel(IntEnum):
    """Same values as diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0  # tracking
    WARN = 1  # degraded
    ERROR = 2  # lost


@dataclass(frozen=True)
class LossThresholds:
    min_area_px: float = 30.0  # below: lost
    collapse_ratio: float = 0.25  # area below this share of the reference area: lost
    growth_warn_ratio: float = 2.5  # area changed by more than this factor: degraded
    lost_colour_fraction: float = 0.35  # share of object colour inside, below: lost
    warn_colour_fraction: float = 0.7  # below: degraded
    lost_border_fraction: float = 0.5  # share of points on the image border, above: lost
    warn_edge_fraction: float = 0.5  # share of points on the object's edge, below: degraded
    # Share of object-like pixels just outside the snake (histogram appearance), above:
    # degraded (on the development videos such frames had a mean IoU of 0.45, the others 0.75)
    warn_band_fraction: float = 0.25


@dataclass(frozen=True)
class TrackAssessment:
    level: TrackLevel
    message: str


def assess_track(
    area: float,
    reference_area: float,
    colour_fraction: float,
    border_fraction: float,
    thresholds: LossThresholds,
    edge_fraction: float = 1.0,
    band_fraction: float = 0.0,
) -> TrackAssessment:
    """The level of a snake after a frame, with the reason in words."""
    if area < thresholds.min_area_px:
        return TrackAssessment(TrackLevel.ERROR, f'lost: area {area:.0f} px² collapsed')
    if area < thresholds.collapse_ratio * reference_area:
        return TrackAssessment(
            TrackLevel.ERROR,
            f'lost: area {area:.0f} px² fell below {thresholds.collapse_ratio:.0%} of '
            f'{reference_area:.0f} px²',
        )
    if border_fraction > thresholds.lost_border_fraction:
        return TrackAssessment(
            TrackLevel.ERROR, f'lost: {border_fraction:.0%} of the points on the image border'
        )
    if colour_fraction < thresholds.lost_colour_fraction:
        return TrackAssessment(
            TrackLevel.ERROR, f'lost: only {colour_fraction:.0%} of the inside has the colour'
        )
    if colour_fraction < thresholds.warn_colour_fraction:
        return TrackAssessment(
            TrackLevel.WARN, f'degraded: {colour_fraction:.0%} of the inside has the colour'
        )
    if edge_fraction < thresholds.warn_edge_fraction:
        return TrackAssessment(
            TrackLevel.WARN, f'degraded: only {edge_fraction:.0%} of the points on an edge'
        )
    if band_fraction > thresholds.warn_band_fraction:
        return TrackAssessment(
            TrackLevel.WARN,
            f'degraded: {band_fraction:.0%} of its surroundings look like the object')
    ratio = area / reference_area if reference_area > 0 else 1.0
    if ratio > thresholds.growth_warn_ratio or ratio < 1.0 / thresholds.growth_warn_ratio:
        return TrackAssessment(TrackLevel.WARN, f'degraded: area changed {ratio:.1f}×')
    if border_fraction > 0:
        return TrackAssessment(TrackLevel.WARN, 'degraded: touching the image border')
    return _TRACKING


_TRACKING = TrackAssessment(TrackLevel.OK, 'tracking')  # frozen: one for every good frame
