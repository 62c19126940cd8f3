"""Contact, friction and arm motion: no penetration, real contact, lift or slip."""

from __future__ import annotations

import functools
import itertools
import math

import cv2
import numpy as np
import pytest
import yaml

from fma_sim_camera.finger_outline import silhouette
from fma_sim_camera.kinematics import forward
from fma_sim_camera.physics import T_TOLERANCE, solve_finger
from fma_sim_camera.scenario import GRAVITY, load_scenario, parse_scenario, scenario_path
from fma_sim_camera.scene import rectangle
from fma_sim_camera.world import TABLE, World
from grasp_common.collision import outline_distance, polygons_overlap
from grasp_common.polygons import object_on_left, points_in_polygon, signed_area

DT = 1.0 / 30.0


@functools.cache
def _contact_pressure(scenario: str, chambers: tuple[str, ...]) -> float:
    """The lowest pressure at which the fingers touch (bisection on a fresh world)."""
    world = World.from_scenario(scenario)
    low, high = 0.0, 200e3
    for _ in range(30):
        mid = 0.5 * (low + high)
        world.reset()
        state = world.advance(DT, dict.fromkeys(chambers, mid))
        if any(state.fingers[c.split('_')[0]].contact.obstacle for c in chambers):
            high = mid
        else:
            low = mid
    return high


def contact_pressure(world: World, chambers: list[str]) -> float:
    return _contact_pressure(world.scenario.name, tuple(chambers))


def assert_no_penetration(world: World) -> None:
    truth = world.truth()
    obstacles = {o.name: truth[o.name] for o in world.scenario.objects}
    table = world.scene.table_polygon()
    for finger in world.scenario.fingers:
        polygon = truth[finger.name]
        for name, shape in obstacles.items():
            assert not polygons_overlap(polygon, shape), f'{finger.name} inside {name}'
        if table is not None:
            assert not polygons_overlap(polygon, table), f'{finger.name} inside the table'


def test_polygon_helpers():
    square = rectangle((10.0, 10.0), (4.0, 4.0))
    assert signed_area(square) == pytest.approx(-16.0)  # object on the left, y down
    assert signed_area(object_on_left(square[::-1])) == pytest.approx(-16.0)
    assert polygons_overlap(square, rectangle((13.0, 10.0), (4.0, 4.0)))
    assert polygons_overlap(square, rectangle((14.0, 10.0), (4.0, 4.0)))  # touching edges
    assert not polygons_overlap(square, rectangle((14.5, 10.0), (4.0, 4.0)))
    assert polygons_overlap(square, rectangle((10.0, 10.0), (1.0, 1.0)))  # nested
    assert outline_distance(square, rectangle((14.5, 10.0), (4.0, 4.0))) == pytest.approx(0.5)
    inside = points_in_polygon(np.array([[10.0, 10.0], [20.0, 10.0]]), square)
    assert inside.tolist() == [True, False]


@pytest.mark.parametrize('name', ['touch', 'grasp_extract'])
def test_no_penetration_at_any_pressure(name):
    world = World.from_scenario(name)
    chambers = [c for f in world.scenario.fingers for c in f.chambers]
    levels = (0.0, 60e3, 120e3, 250e3, 600e3)
    fingers = [f.name for f in world.scenario.fingers]
    for state in itertools.product((0, 1), repeat=3):  # the eight valve states per finger
        for level in levels:
            pressures = {f'{finger}_{c}': level * on
                         for finger in fingers for c, on in zip('abc', state, strict=True)}
            world.advance(DT, pressures)
            assert_no_penetration(world)
    # Continuous sweeps of every chamber, and pressures that ramp past contact.
    for chamber in chambers:
        for level in np.linspace(0.0, 300e3, 13):
            world.advance(DT, {c: (level if c == chamber else 0.0) for c in chambers})
            assert_no_penetration(world)


def test_touch_makes_real_contact_and_pushes_harder_with_more_pressure():
    world = World.from_scenario('touch')
    p_contact = contact_pressure(world, ['finger1_a'])
    assert 80e3 < p_contact < 140e3
    frame = world.step(DT, {'finger1_a': 0.5 * p_contact})
    assert frame.state.fingers['finger1'].contact.obstacle is None
    assert world.distance('finger1', 'block') > 10.0
    forces = []
    for factor in (1.02, 1.1, 1.3):
        state = world.step(DT, {'finger1_a': factor * p_contact}).state
        contact = state.fingers['finger1'].contact
        assert contact.obstacle == 'block'
        assert world.distance('finger1', 'block') < 1.0  # what the paper's test reports
        assert contact.normal[0] > 0.9  # it pushes the block to the right
        assert contact.fraction < 1.0
        forces.append(contact.force)
    assert 0.0 < forces[0] < forces[1] < forces[2]


def test_fingers_do_not_pass_through_each_other():
    world = World.from_scenario('grasp_extract')
    # Lift the open gripper above the bolt, then close it hard on nothing.
    for _ in range(50):
        world.advance(DT, z=0.03)
    for pressure in np.linspace(0.0, 170e3, 18):
        world.advance(DT, {'finger1_a': pressure, 'finger2_a': pressure})
        truth = world.truth()
        assert not polygons_overlap(truth['finger1'], truth['finger2'])
    contacts = {f.contact.obstacle for f in world.state().fingers.values()}
    assert contacts & {'finger1', 'finger2'}  # they met
    assert outline_distance(world.truth()['finger1'], world.truth()['finger2']) < 1.0
    assert_no_penetration(world)


def test_finger_stops_on_the_table_too():
    data = yaml.safe_load(scenario_path('touch').read_text())
    del data['objects']['block']
    data['arm']['palm_bottom'] = 0.0048  # lower: a straight finger ends 3 px above the table
    world = World(parse_scenario(data, 'low'))
    world.step(DT, {'finger1_a': 40e3, 'finger1_b': 40e3, 'finger1_c': 40e3})  # extends
    contact = world.state().fingers['finger1'].contact
    assert contact.obstacle == TABLE
    assert_no_penetration(world)


class Moment:
    """What a test looks at after each step: the state and the true outlines."""

    def __init__(self, world: World) -> None:
        self.state = world.state()
        self.truth = world.truth()


def lift(world: World, pressure: float, z: float, seconds: float) -> list[Moment]:
    chambers = {'finger1_a': pressure, 'finger2_a': pressure}
    for _ in range(10):  # close
        world.advance(DT, chambers, 0.0)
    moments = []
    for _ in range(int(seconds / DT)):
        world.advance(DT, chambers, z)
        moments.append(Moment(world))
    return moments


def test_a_firm_grasp_lifts_the_bolt():
    world = World.from_scenario('grasp_extract')
    p_contact = contact_pressure(world, ['finger1_a', 'finger2_a'])
    assert 25e3 < p_contact < 60e3
    start = world.state().object_centers['bolt'][1]
    frames = lift(world, 1.3 * p_contact, 0.02, 1.5)
    end = frames[-1].state
    assert end.arm_z == pytest.approx(0.02)
    assert end.object_centers['bolt'][1] - start == pytest.approx(0.02, abs=1e-4)
    assert end.free_objects['bolt'].held
    for frame in frames[::5]:
        assert frame.state.free_objects['bolt'].held
        for finger in ('finger1', 'finger2'):
            assert outline_distance(frame.truth[finger], frame.truth['bolt']) < 1.0
    assert_no_penetration(world)


def test_a_weak_grasp_slips_and_the_bolt_stays_behind():
    world = World.from_scenario('grasp_extract')
    p_contact = contact_pressure(world, ['finger1_a', 'finger2_a'])
    start = world.state().object_centers['bolt'][1]
    frames = lift(world, 1.01 * p_contact, 0.03, 2.0)
    touching = [outline_distance(f.truth['finger1'], f.truth['bolt']) < 1.0 for f in frames]
    assert touching[0]  # it was grasped ...
    assert not any(f.state.free_objects['bolt'].held for f in frames)
    assert frames[-1].state.arm_z == pytest.approx(0.03)
    assert frames[-1].state.object_centers['bolt'][1] == pytest.approx(start, abs=1e-6)
    assert not touching[-1]  # ... and the fingers slid off its top
    assert_no_penetration(world)


def test_the_slip_bolt_needs_a_firmer_grasp():
    grasp, slip = World.from_scenario('grasp_extract'), World.from_scenario('slip')
    p_contact = contact_pressure(grasp, ['finger1_a', 'finger2_a'])
    assert contact_pressure(slip, ['finger1_a', 'finger2_a']) == pytest.approx(p_contact)
    bolt_start = slip.state().object_centers['bolt'][1]
    frames = lift(slip, 1.3 * p_contact, 0.02, 1.2)  # lifts the grasp_extract bolt (above)
    assert frames[-1].state.object_centers['bolt'][1] == pytest.approx(bolt_start, abs=1e-6)
    slip.reset()
    frames = lift(slip, 2.5 * p_contact, 0.02, 1.2)
    assert frames[-1].state.object_centers['bolt'][1] - bolt_start == pytest.approx(0.02,
                                                                                    abs=1e-4)
    # The friction that holds it really is enough for its weight, and barely at 1.3×.
    bolt = slip.scenario.object('bolt')
    contacts = [f.contact for f in frames[-1].state.fingers.values()]
    grip = min(abs(c.push_x) for c in contacts)
    assert bolt.friction * 2.0 * grip >= bolt.mass * GRAVITY


def test_a_lifted_bolt_falls_back_when_the_fingers_open():
    world = World.from_scenario('grasp_extract')
    p_contact = contact_pressure(world, ['finger1_a', 'finger2_a'])
    table_rest = world.state().object_centers['bolt'][1]
    lift(world, 1.5 * p_contact, 0.02, 1.2)
    assert world.state().object_centers['bolt'][1] > table_rest + 0.019
    heights = []
    for _ in range(30):
        state = world.advance(DT, {'finger1_a': 0.0, 'finger2_a': 0.0})
        heights.append(state.object_centers['bolt'][1])
    assert heights[-1] == pytest.approx(table_rest)
    # It fell under gravity: the first steps follow ½·g·t², roughly.
    drop = heights[0] - heights[5]
    assert drop > 0.0 and drop < 0.5 * GRAVITY * (6 * DT) ** 2 * 1.5
    assert_no_penetration(world)


def test_arm_moves_at_its_speed_limit_within_its_range():
    world = World.from_scenario('touch')
    arm = world.scenario.arm
    z = [world.advance(DT, z=1.0).arm_z for _ in range(15)]
    np.testing.assert_allclose(np.diff(z), arm.max_speed * DT, rtol=1e-9)
    for _ in range(90):
        state = world.advance(DT, z=1.0)
    assert state.arm_z == pytest.approx(arm.z_max)
    assert state.arm_target == pytest.approx(arm.z_max)
    # The truth moves with it: 1 m up is pixels_per_metre pixels up the image.
    start = World.from_scenario('touch').truth()['finger1'][:, 1].min()
    assert world.truth()['finger1'][:, 1].min() == pytest.approx(
        start - arm.z_max * world.projection.pixels_per_metre, abs=1e-6)


def test_arm_stops_where_the_fingers_reach_the_table():
    data = yaml.safe_load(scenario_path('touch').read_text())
    data['arm']['z_range'] = [-0.05, 0.03]
    world = World(parse_scenario(data, 'deep'))
    for _ in range(120):
        state = world.advance(DT, z=-0.05)
    assert state.arm_blocked
    gap_px = (world.scene.table_polygon()[:, 1].min()
              - world.truth()['finger1'][:, 1].max())
    assert 0.0 < gap_px < 0.01
    assert state.arm_z == pytest.approx(-0.016, abs=1e-4)  # 64 px of clearance at the start
    assert_no_penetration(world)


def test_friction_model_by_hand():
    from fma_sim_camera.physics import Contact, FreeObjectState, step_free_object

    bolt = load_scenario('grasp_extract').object('bolt')
    weight = bolt.mass * GRAVITY
    firm = [Contact('bolt', 0.5, weight, (1.0, 0.0)), Contact('bolt', 0.5, weight, (-1.0, 0.0))]
    one_side = [Contact('bolt', 0.5, 10 * weight, (1.0, 0.0))]
    rest = FreeObjectState(0.0, 0.0, False)
    held = step_free_object(bolt, rest, firm, 0.02, DT, 0.0)
    assert held.held and held.velocity == pytest.approx(0.02)
    # One finger alone cannot hold it, however hard it pushes.
    assert not step_free_object(bolt, rest, one_side, 0.02, DT, 0.0).held
    # In the air with a weak grip it slides down, slower than free fall.
    weak = [Contact('bolt', 0.5, 0.2 * weight, (1.0, 0.0)),
            Contact('bolt', 0.5, 0.2 * weight, (-1.0, 0.0))]
    air = FreeObjectState(0.01, 0.0, True)
    slid = step_free_object(bolt, air, weak, 0.0, DT, -1.0)
    free = step_free_object(bolt, air, [], 0.0, DT, -1.0)
    expected = -GRAVITY * (1.0 - bolt.friction * 2 * 0.2) * DT
    assert slid.velocity == pytest.approx(expected)
    assert free.velocity == pytest.approx(-GRAVITY * DT)
    assert math.isclose(slid.center_y, 0.01 + expected * DT)


@pytest.mark.parametrize('pressure', [45e3, 60e3, 120e3])
def test_the_contact_search_does_not_depend_on_the_hint(pressure):
    """Galloping from any hint, or scanning without one, finds the same share k·T: the
    largest whose shape is clear while the next one overlaps."""
    world = World.from_scenario('grasp_extract')
    state = world.advance(DT, {'finger1_a': pressure})
    finger = world.scenario.fingers[0]
    truth = world.truth()
    obstacles = {'bolt': truth['bolt'], 'finger2': truth['finger2'],
                 TABLE: world.scene.table_polygon()}
    strains = np.array(state.fingers['finger1'].strains)
    reached = state.fingers['finger1'].contact.fraction
    assert state.fingers['finger1'].contact.obstacle == 'bolt'
    answers = [solve_finger(world.scene, finger, strains, world.arm_z, obstacles, hint)
               for hint in (None, reached, reached - 0.2, reached + 0.05, 1e-4, 0.9999)]
    for answer in answers:
        assert answer.contact.obstacle == 'bolt'
        assert answer.contact.fraction == reached
        np.testing.assert_array_equal(answer.polygon, truth['finger1'])
        assert answer.contact.force == answers[0].contact.force

    def clear(share: float) -> bool:
        polygon = world.scene.finger_polygon(finger, forward(share * strains, finger.geometry),
                                             world.arm_z)
        return not any(polygons_overlap(polygon, o) for o in obstacles.values())

    k = round(reached / T_TOLERANCE)
    assert clear(k * T_TOLERANCE) and not clear((k + 1) * T_TOLERANCE)


def test_the_silhouette_keeps_the_float64_vertices_that_opencv_keeps():
    """The simplified outline is the unsimplified one's vertices that approxPolyDP keeps
    (matched back by value), so the physics' polygon is exact, not float32."""
    world = World.from_scenario('grasp_extract')
    finger = world.scenario.fingers[0]
    radius = finger.radius * world.projection.pixels_per_metre
    for strains in ([0.0, 0.0, 0.0], [0.03, 0.0, 0.0], [0.08, 0.0, 0.0], [0.05, 0.06, 0.0]):
        pose = forward(np.array(strains), finger.geometry)
        centre = world.scene.finger_centre_pixels(finger, pose, 0.01)
        full = silhouette(centre, radius, tolerance_px=0.0)
        rounded = full.astype(np.float32)
        kept = cv2.approxPolyDP(rounded.reshape(-1, 1, 2), 0.1, True).reshape(-1, 2)
        first_match = np.argmax(np.all(rounded[None] == kept[:, None], axis=2), axis=1)
        np.testing.assert_array_equal(silhouette(centre, radius), full[np.unique(first_match)])
