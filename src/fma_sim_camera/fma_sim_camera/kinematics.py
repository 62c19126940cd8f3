"""Three-chamber constant-curvature model of one FMA finger (Webster & Jones 2010).

A finger is a rubber tube of rest length ``L0`` with three chambers at 0°, 120° and 240°
around its axis, each at distance ``r`` from the axis. Inflating a chamber lengthens it by
the strain εᵢ; the finger then bends *away* from the inflated chamber along a circular arc:

    Cx = ε1 − (ε2 + ε3)/2,   Cy = (√3/2)(ε2 − ε3),   l = L0·(1 + (ε1 + ε2 + ε3)/3)
    θ  = (2·L0/(3r))·√(ε1² + ε2² + ε3² − ε1ε2 − ε2ε3 − ε3ε1) = (2·L0/(3r))·|C|
    φ  = atan2(−Cy, −Cx)   (φ = 0 when θ ≈ 0, where the bending plane is undefined)

(Cx, Cy) is the strain-weighted sum of the chamber directions, so the bending direction
(cos φ, sin φ) points opposite to it. Angles are in the finger's cross-section, measured
from chamber a. Pure numpy, no ROS.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import itertools
import math

import numpy as np

#: Below this bending angle (rad) the bending plane φ is undefined and reported as 0.
THETA_EPSILON = 1e-9

#: Directions of chambers a, b, c in the finger's cross-section (rad).
CHAMBER_ANGLES = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
_CHAMBER_DIRECTIONS = np.array([[math.cos(a), math.sin(a)] for a in CHAMBER_ANGLES])

#: The eight on/off states of the three valves of a finger (a, b, c), as in the paper.
BINARY_STATES: tuple[tuple[int, int, int], ...] = tuple(
    (a, b, c) for a, b, c in itertools.product((0, 1), repeat=3)
)


@dataclass(frozen=True)
class FingerPose:
    """Shape of one finger: bending angle θ (rad, ≥ 0), bending plane φ (rad), length l (m)."""

    theta: float
    phi: float
    length: float


@dataclass(frozen=True)
class FingerGeometry:
    """What the model needs of a finger: rest length ``L0`` and chamber offset ``r`` (m)."""

    rest_length: float
    chamber_offset: float

    @property
    def bending_gain(self) -> float:
        """θ per unit of |C|: 2·L0/(3r)."""
        return 2.0 * self.rest_length / (3.0 * self.chamber_offset)


def forward(strains: Sequence[float] | np.ndarray, geometry: FingerGeometry) -> FingerPose:
    """Pose of a finger from its three chamber strains (ε_a, ε_b, ε_c)."""
    e1, e2, e3 = (float(e) for e in strains)
    cx = e1 - 0.5 * (e2 + e3)
    cy = 0.5 * math.sqrt(3.0) * (e2 - e3)
    quadratic = e1 * e1 + e2 * e2 + e3 * e3 - e1 * e2 - e2 * e3 - e3 * e1
    theta = geometry.bending_gain * math.sqrt(max(quadratic, 0.0))
    phi = math.atan2(-cy, -cx) if theta > THETA_EPSILON else 0.0
    length = geometry.rest_length * (1.0 + (e1 + e2 + e3) / 3.0)
    return FingerPose(theta=theta, phi=phi, length=length)


def inverse(pose: FingerPose, geometry: FingerGeometry) -> np.ndarray:
    """The chamber strains (ε_a, ε_b, ε_c) that give ``pose`` (exact inverse of :func:`forward`).

    The mean strain sets the length; the bending vector C = (3r·θ/(2·L0))·(−cos φ, −sin φ) is
    shared out as εᵢ = mean + (2/3)·C·uᵢ, since Σ (C·uᵢ)·uᵢ = (3/2)·C for the three chamber
    directions uᵢ. Strains may come out negative: such a pose needs a chamber to contract.
    """
    mean = pose.length / geometry.rest_length - 1.0
    magnitude = pose.theta / geometry.bending_gain
    c = -magnitude * np.array([math.cos(pose.phi), math.sin(pose.phi)])
    return mean + (2.0 / 3.0) * (_CHAMBER_DIRECTIONS @ c)


def arc(pose: FingerPose, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(radial, axial) offsets (m) of the centre line at arc fractions ``u`` in [0, 1].

    A constant-curvature arc of length l bent by θ: radial l·(1 − cos θu)/θ, axial
    l·sin(θu)/θ; a straight finger (θ ≈ 0) is the axis itself.
    """
    if pose.theta > THETA_EPSILON:
        angle = pose.theta * u
        return (pose.length * (1.0 - np.cos(angle)) / pose.theta,
                pose.length * np.sin(angle) / pose.theta)
    return np.zeros_like(u), pose.length * u


def backbone(pose: FingerPose, samples: int) -> np.ndarray:
    """Points of the finger's centre line, base to tip, in the finger's own frame (m).

    Columns: (lateral along the bending direction in the cross-section's chamber-a axis,
    lateral along the perpendicular axis, axial from the base towards the tip); shape
    (samples, 3). The arc has curvature θ/l; a straight finger is the axis itself.
    """
    radial, axial = arc(pose, np.linspace(0.0, 1.0, samples))
    return np.column_stack((radial * math.cos(pose.phi), radial * math.sin(pose.phi), axial))


class StrainModel:
    """Chamber strain from gauge pressure: ε = f(p).

    Linear (``gain_per_pa``) by default, or a calibration curve of (pressure, strain) pairs
    starting at (0, 0), both strictly increasing, interpolated linearly and held constant
    beyond its last point. Vacuum does not shorten a
    chamber (f(p ≤ 0) = f(0)), and the rubber saturates at ``max_strain``.
    """

    def __init__(
        self,
        gain_per_pa: float = 6.0e-7,
        max_strain: float = 0.1,
        curve_pa: Sequence[float] | None = None,
        curve_strain: Sequence[float] | None = None,
    ) -> None:
        if not (math.isfinite(max_strain) and max_strain > 0.0):
            raise ValueError(f'max_strain must be positive, got {max_strain}')
        self.max_strain = float(max_strain)
        self.gain_per_pa = float(gain_per_pa)
        if (curve_pa is None) != (curve_strain is None):
            raise ValueError('a calibration curve needs both pressure_pa and strain lists')
        if curve_pa is None:
            if not (math.isfinite(self.gain_per_pa) and self.gain_per_pa > 0.0):
                raise ValueError(f'gain_per_pa must be positive, got {gain_per_pa}')
            self.curve: tuple[np.ndarray, np.ndarray] | None = None
            return
        pressures = np.asarray(curve_pa, dtype=float)
        strains = np.asarray(curve_strain, dtype=float)
        if pressures.ndim != 1 or pressures.shape != strains.shape or pressures.size < 2:
            raise ValueError(
                'calibration curve: pressure_pa and strain must be lists of the same length (≥ 2)'
            )
        if not (np.all(np.isfinite(pressures)) and np.all(np.isfinite(strains))):
            raise ValueError('calibration curve: every value must be finite')
        if np.any(np.diff(pressures) <= 0.0) or np.any(np.diff(strains) <= 0.0):
            raise ValueError(
                'calibration curve: pressure_pa and strain must both be strictly increasing'
            )
        if pressures[0] != 0.0 or strains[0] != 0.0:
            raise ValueError('calibration curve: the first point must be (0 Pa, strain 0)')
        self.curve = (pressures, strains)

    def strain(self, pressure_pa: float | np.ndarray) -> np.ndarray:
        """ε for gauge pressure(s) in Pa, clipped to [0, max_strain]."""
        p = np.maximum(np.asarray(pressure_pa, dtype=float), 0.0)
        eps = self.gain_per_pa * p if self.curve is None else np.interp(p, *self.curve)
        return np.clip(eps, 0.0, self.max_strain)

    def pressure(self, strain: float | np.ndarray) -> np.ndarray:
        """The gauge pressure (Pa) that gives ``strain``: the inverse of :meth:`strain`.

        Raises ``ValueError`` for a strain the chamber cannot reach (negative, or beyond
        saturation or the calibrated range).
        """
        eps = np.asarray(strain, dtype=float)
        tolerance = 1e-12
        if np.any(eps < -tolerance) or np.any(eps > self.max_strain + tolerance):
            raise ValueError(
                f'strain {eps} outside what a chamber reaches [0, {self.max_strain}]'
            )
        eps = np.clip(eps, 0.0, self.max_strain)
        if self.curve is None:
            return eps / self.gain_per_pa
        pressures, strains = self.curve
        if np.any(eps > strains[-1] + tolerance):
            raise ValueError(f'strain {eps} beyond the calibrated range (max {strains[-1]})')
        return np.interp(eps, strains, pressures)


def pose_from_pressures(
    pressures_pa: Sequence[float], geometry: FingerGeometry, model: StrainModel
) -> FingerPose:
    """Forward model from the three chamber pressures (Pa) of a finger."""
    return forward(model.strain(np.asarray(pressures_pa, dtype=float)), geometry)


def pressures_for_pose(
    pose: FingerPose, geometry: FingerGeometry, model: StrainModel
) -> np.ndarray:
    """Inverse model: the three chamber pressures (Pa) that give ``pose``."""
    return model.pressure(inverse(pose, geometry))
