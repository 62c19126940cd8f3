"""The three-chamber constant-curvature model against hand-computed cases, both ways."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fma_sim_camera.finger_outline import centre_line_world
from fma_sim_camera.kinematics import (
    BINARY_STATES,
    FingerGeometry,
    FingerPose,
    StrainModel,
    backbone,
    forward,
    inverse,
    pose_from_pressures,
    pressures_for_pose,
)

GEOMETRY = FingerGeometry(rest_length=0.045, chamber_offset=0.002)
GAIN = 2.0 * 0.045 / (3.0 * 0.002)  # θ per unit |C| = 15


def angle_difference(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2.0 * math.pi) - math.pi)


def test_straight_finger_without_strain():
    pose = forward([0.0, 0.0, 0.0], GEOMETRY)
    assert pose == FingerPose(theta=0.0, phi=0.0, length=0.045)
    line = backbone(pose, 5)
    np.testing.assert_allclose(line[:, :2], 0.0)
    np.testing.assert_allclose(line[:, 2], np.linspace(0.0, 0.045, 5))


def test_single_chamber_bends_away_from_it():
    e = 0.06
    # Chamber a alone: Cx = e, Cy = 0, so θ = 15·e, φ = atan2(0, −e) = π, l = L0(1 + e/3).
    pose = forward([e, 0.0, 0.0], GEOMETRY)
    assert pose.theta == pytest.approx(GAIN * e)
    assert angle_difference(pose.phi, math.pi) < 1e-12
    assert pose.length == pytest.approx(0.045 * (1.0 + e / 3.0))
    # Chamber b (at 120°) alone: Cx = −e/2, Cy = √3/2·e, φ = atan2(−√3/2, 1/2) = −60°.
    pose_b = forward([0.0, e, 0.0], GEOMETRY)
    assert pose_b.theta == pytest.approx(GAIN * e)
    assert angle_difference(pose_b.phi, math.radians(-60.0)) < 1e-12
    # Chamber c (at 240°) alone: φ = +60°.
    assert angle_difference(forward([0.0, 0.0, e], GEOMETRY).phi, math.radians(60.0)) < 1e-12
    # The tip moves away from the chamber: chamber a sits at +x in the cross-section.
    tip = backbone(pose, 50)[-1]
    radius = pose.length / pose.theta
    assert tip[0] == pytest.approx(-radius * (1.0 - math.cos(pose.theta)))
    assert tip[1] == pytest.approx(0.0, abs=1e-15)
    assert tip[2] == pytest.approx(radius * math.sin(pose.theta))


def test_two_chambers_bend_away_from_their_middle():
    e = 0.04
    # a and b: Cx = e/2, Cy = √3/2·e, |C| = e (ε1² + ε2² − ε1ε2 = e²), φ = −120° (= 240°).
    pose = forward([e, e, 0.0], GEOMETRY)
    assert pose.theta == pytest.approx(GAIN * e)
    assert angle_difference(pose.phi, math.radians(240.0)) < 1e-12
    assert pose.length == pytest.approx(0.045 * (1.0 + 2.0 * e / 3.0))
    # Unequal: a = 0.05, c = 0.02: Cx = 0.04, Cy = −√3/2·0.02.
    pose = forward([0.05, 0.0, 0.02], GEOMETRY)
    cx, cy = 0.05 - 0.01, -math.sqrt(3.0) / 2.0 * 0.02
    assert pose.theta == pytest.approx(GAIN * math.hypot(cx, cy))
    assert angle_difference(pose.phi, math.atan2(-cy, -cx)) < 1e-12


def test_all_three_chambers_only_extend():
    pose = forward([0.05, 0.05, 0.05], GEOMETRY)
    assert pose.theta == pytest.approx(0.0, abs=1e-12)
    assert pose.phi == 0.0  # guarded: no bending plane
    assert pose.length == pytest.approx(0.045 * 1.05)


def test_bending_plane_guard_near_straight():
    for strains in ([1e-15, 0.0, 0.0], [0.02, 0.02 + 1e-16, 0.02], [0.0, 0.0, 0.0]):
        pose = forward(strains, GEOMETRY)
        assert math.isfinite(pose.phi) and math.isfinite(pose.theta)
        assert pose.phi == 0.0
    # Round-off can make the quadratic form slightly negative: still finite.
    assert math.isfinite(forward([0.1, 0.1, 0.1 + 1e-17], GEOMETRY).theta)


def test_the_eight_binary_states_give_eight_positions():
    e = 0.05
    tips = {}
    for state in BINARY_STATES:
        pose = forward([e * s for s in state], GEOMETRY)
        tips[state] = backbone(pose, 20)[-1]
        if sum(state) in (0, 3):
            assert pose.theta == pytest.approx(0.0, abs=1e-12)
        else:
            assert pose.theta == pytest.approx(GAIN * e)  # |C| = e for one or two chambers
    assert len(BINARY_STATES) == 8
    points = np.array(list(tips.values()))
    distances = np.linalg.norm(points[:, None] - points[None], axis=2)
    assert np.min(distances[~np.eye(8, dtype=bool)]) > 1e-3  # eight distinct tip positions
    assert tips[(1, 1, 1)][2] > tips[(0, 0, 0)][2]  # all three: longer, straight
    # The six bends point in six directions 60° apart.
    directions = sorted(math.degrees(math.atan2(t[1], t[0])) % 360.0
                        for s, t in tips.items() if 0 < sum(s) < 3)
    np.testing.assert_allclose(np.diff(directions), 60.0, atol=1e-9)


def test_bending_out_of_the_image_plane_looks_shorter():
    pose = forward([0.06, 0.0, 0.0], GEOMETRY)
    in_plane = centre_line_world(pose, 0.0, 40)  # bends along −X, in the image plane
    towards_camera = centre_line_world(pose, -math.pi / 2.0, 40)  # bends along depth
    straight = centre_line_world(forward([0.0, 0.0, 0.0], GEOMETRY), 0.0, 40)

    def projected_length(line: np.ndarray) -> float:
        return float(np.sum(np.linalg.norm(np.diff(line[:, :2], axis=0), axis=1)))

    assert projected_length(in_plane) == pytest.approx(pose.length, rel=1e-3)
    assert projected_length(towards_camera) < 0.9 * projected_length(in_plane)
    np.testing.assert_allclose(towards_camera[:, 0], 0.0, atol=1e-15)  # no sideways motion
    assert abs(towards_camera[-1, 2]) > 0.01  # it went towards the camera instead
    assert projected_length(straight) == pytest.approx(0.045)


def test_inverse_round_trip_from_strains():
    rng = np.random.default_rng(4)
    for strains in rng.uniform(0.0, 0.1, size=(200, 3)):
        np.testing.assert_allclose(inverse(forward(strains, GEOMETRY), GEOMETRY), strains,
                                   atol=1e-12)


def test_inverse_round_trip_from_poses():
    rng = np.random.default_rng(5)
    for theta, phi, stretch in zip(rng.uniform(0.01, 1.5, 100), rng.uniform(-math.pi, math.pi, 100),
                                   rng.uniform(0.0, 0.05, 100), strict=True):
        pose = FingerPose(theta, phi, 0.045 * (1.0 + stretch))
        again = forward(inverse(pose, GEOMETRY), GEOMETRY)
        assert again.theta == pytest.approx(theta)
        assert angle_difference(again.phi, phi) < 1e-9
        assert again.length == pytest.approx(pose.length)


def test_linear_strain_model_saturates_and_ignores_vacuum():
    model = StrainModel(gain_per_pa=6e-7, max_strain=0.1)
    np.testing.assert_allclose(model.strain([-5e3, 0.0, 50e3, 1e6]), [0.0, 0.0, 0.03, 0.1])
    assert float(model.pressure(0.03)) == pytest.approx(50e3)
    with pytest.raises(ValueError, match='outside'):
        model.pressure(0.2)
    with pytest.raises(ValueError, match='gain_per_pa'):
        StrainModel(gain_per_pa=0.0)


def test_calibration_curve_strain_model():
    model = StrainModel(max_strain=0.12, curve_pa=[0.0, 50e3, 100e3, 200e3],
                        curve_strain=[0.0, 0.01, 0.05, 0.08])
    np.testing.assert_allclose(model.strain([25e3, 75e3, 150e3, 400e3]),
                               [0.005, 0.03, 0.065, 0.08])
    np.testing.assert_allclose(model.pressure([0.005, 0.03, 0.065]), [25e3, 75e3, 150e3])
    with pytest.raises(ValueError, match='calibrated range'):
        model.pressure(0.1)
    with pytest.raises(ValueError, match='strictly increasing'):
        StrainModel(curve_pa=[0.0, 50e3, 40e3], curve_strain=[0.0, 0.01, 0.02])
    with pytest.raises(ValueError, match='first point'):
        StrainModel(curve_pa=[10e3, 50e3], curve_strain=[0.0, 0.01])
    with pytest.raises(ValueError, match='both'):
        StrainModel(curve_pa=[0.0, 50e3])


def test_pressures_round_trip_through_the_pose():
    model = StrainModel(gain_per_pa=6e-7, max_strain=0.1)
    for pressures in ([120e3, 0.0, 0.0], [30e3, 90e3, 10e3], [50e3, 50e3, 50e3]):
        pose = pose_from_pressures(pressures, GEOMETRY, model)
        np.testing.assert_allclose(pressures_for_pose(pose, GEOMETRY, model), pressures,
                                   atol=1e-6)
