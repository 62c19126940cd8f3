"""The headless world API that the camera node and other packages' tests use."""

from __future__ import annotations

import numpy as np
import pytest

from fma_sim_camera.world import World
from grasp_common.chambers import CHAMBER_NAMES
from grasp_common.polygons import signed_area

DT = 1.0 / 30.0


def test_step_returns_image_truth_and_state():
    world = World.from_scenario('grasp_extract')
    frame = world.step(DT, {'finger1_a': 30e3}, z=0.0)
    assert frame.image.shape == (480, 640, 3) and frame.image.dtype == np.uint8
    assert list(frame.truth) == ['finger1', 'finger2', 'bolt']
    assert frame.index == 1 and frame.time == pytest.approx(DT)
    assert frame.state.pressures['finger1_a'] == 30e3
    assert frame.state.pressures['finger2_a'] == 0.0
    for name, polygon in frame.truth.items():
        assert polygon.ndim == 2 and polygon.shape[1] == 2 and len(polygon) >= 4
        assert signed_area(polygon) < 0.0, f'{name}: not object-on-the-left'
        assert not np.allclose(polygon[0], polygon[-1]), f'{name}: first point repeated'
        assert polygon[:, 0].min() >= 0 and polygon[:, 0].max() <= 639
        assert polygon[:, 1].min() >= 0 and polygon[:, 1].max() <= 479
    assert world.chamber_names == CHAMBER_NAMES


def test_pressures_move_the_finger_towards_the_object():
    world = World.from_scenario('grasp_extract')
    before = world.truth()
    after = world.step(DT, {'finger1_a': 30e3, 'finger2_a': 30e3}).truth
    # finger1 (left of the bolt) closes to the right, finger2 to the left; the tip rises.
    assert after['finger1'][:, 0].max() > before['finger1'][:, 0].max() + 10
    assert after['finger2'][:, 0].min() < before['finger2'][:, 0].min() - 10
    assert after['finger1'][:, 1].max() < before['finger1'][:, 1].max()
    np.testing.assert_array_equal(after['bolt'], before['bolt'])


def test_missing_names_keep_their_pressure_and_bad_ones_are_refused():
    world = World.from_scenario('touch')
    world.step(DT, {'finger1_a': 50e3})
    world.step(DT, {'finger1_b': 10e3})
    assert world.state().pressures['finger1_a'] == 50e3
    with pytest.raises(ValueError, match="unknown chamber 'finger4_a'"):
        world.step(DT, {'finger4_a': 1.0})
    with pytest.raises(ValueError, match='must be finite'):
        world.step(DT, {'finger1_a': 20e3, 'finger1_c': float('nan')})
    assert world.state().pressures['finger1_a'] == 50e3  # nothing of the bad call applied
    with pytest.raises(ValueError, match='not a number'):
        world.set_pressures({'finger1_a': 'high'})
    with pytest.raises(ValueError, match='finite'):
        world.step(DT, z=float('inf'))
    with pytest.raises(ValueError, match='dt must be'):
        world.step(0.0)
    # Chambers of fingers this scenario has not got are accepted and change nothing.
    truth = world.truth()['finger1']
    world.step(DT, {'finger3_a': 100e3})
    np.testing.assert_array_equal(world.truth()['finger1'], truth)


def test_same_inputs_give_the_same_frames():
    def run(seed: int) -> list:
        world = World.from_scenario('grasp_extract', seed=seed)
        inputs = [({'finger1_a': p, 'finger2_a': p}, 0.0) for p in range(0, 60000, 6000)]
        inputs += [({}, 0.01)] * 5
        return [world.step(DT, pressures, z) for pressures, z in inputs]

    first, second = run(5), run(5)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a.image, b.image)
        for name in a.truth:
            np.testing.assert_array_equal(a.truth[name], b.truth[name])
    other = run(6)
    assert not np.array_equal(first[-1].image, other[-1].image)


def test_reset_goes_back_to_the_start():
    world = World.from_scenario('grasp_extract')
    start = world.truth()
    for _ in range(20):
        world.step(DT, {'finger1_a': 60e3, 'finger2_a': 60e3}, 0.02)
    world.reset()
    assert world.time == 0.0 and world.frame_index == 0 and world.arm_z == 0.0
    for name, polygon in world.truth().items():
        np.testing.assert_allclose(polygon, start[name])


def test_other_image_sizes_scale_the_view():
    small = World.from_scenario('touch', image_size=(320, 240))
    frame = small.step(DT)
    assert frame.image.shape == (240, 320, 3)
    big = World.from_scenario('touch').truth()
    np.testing.assert_allclose(frame.truth['block'],
                               (big['block'] - [319.5, 239.5]) / 2 + [159.5, 119.5])
    k = small.camera_matrix()
    assert k[0, 0] == pytest.approx(320.0) and k[0, 2] == pytest.approx(159.5)


def test_distance_between_parts():
    world = World.from_scenario('touch')
    gap = world.distance('finger1', 'block')
    finger, block = world.truth()['finger1'], world.truth()['block']
    assert gap == pytest.approx(block[:, 0].min() - finger[:, 0].max(), abs=0.5)
