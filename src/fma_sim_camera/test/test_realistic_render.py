"""The realistic look: deterministic per seed, exact truth, light that never moves an edge."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fma_sim_camera.realistic.materials import Material, material
from fma_sim_camera.realistic.renderer import Part, RealisticRenderer
from fma_sim_camera.realistic.textures import TEXTURES, texture
from fma_sim_camera.render import area_coverage
from fma_sim_camera.scenario import DEFAULT_REALISTIC, ScenarioError, load_scenario, parse_scenario
from fma_sim_camera.world import World
from grasp_common.collision import polygons_overlap
from grasp_common.polygons import bounding_box

DT = 1.0 / 30.0


def run(world: World, steps: int = 12) -> list:
    chambers = [f'{f.name}_a' for f in world.scenario.fingers]
    return [world.step(DT, {c: 4000.0 * i for c in chambers}, 0.002 * i) for i in range(steps)]


def test_the_same_seed_gives_the_same_frames_and_another_seed_others():
    first = run(World.from_scenario('grasp_extract', 3, look='realistic'))
    again = run(World.from_scenario('grasp_extract', 3, look='realistic'))
    other = run(World.from_scenario('grasp_extract', 4, look='realistic'))
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.image, b.image)
    assert not np.array_equal(first[-1].image, other[-1].image)


def test_the_look_changes_the_image_and_nothing_else():
    flat = run(World.from_scenario('grasp_extract', 0))
    real = run(World.from_scenario('grasp_extract', 0, look='realistic'))
    for a, b in zip(flat, real, strict=True):
        assert a.truth.keys() == b.truth.keys()
        for name in a.truth:
            np.testing.assert_array_equal(a.truth[name], b.truth[name])
        assert a.state.arm_z == b.state.arm_z
        assert a.state.object_centers == b.state.object_centers
        assert not np.array_equal(a.image, b.image)


def quiet_spec():
    """No sensor effects, no light drift: the image is the composited scene, rounded."""
    sensor = replace(DEFAULT_REALISTIC.sensor, read_noise=0.0, shot_noise=0.0, vignetting=0.0,
                     defocus_sigma=0.0, exposure=0.0, auto_exposure=0.0)
    light = replace(DEFAULT_REALISTIC.light, drift=0.0, wander=0.0)
    return replace(DEFAULT_REALISTIC, sensor=sensor, light=light, distractors=False)


#: Lit as it is, whatever the light: the albedo times the ambient light only.
MATT = Material((120.0, 100.0, 50.0), 'none', 0.0, 0.0, 0.0, 0.0, 1.0)


@pytest.mark.parametrize('offset', [(0.0, 0.0), (0.3, 0.7), (0.5, 0.25)])
def test_an_edge_is_where_the_truth_says(offset):
    """With a part of one colour the image is backdrop + coverage · (part − backdrop), the
    coverage exact: recovered from the image, it is area_coverage to rounding."""
    quiet = quiet_spec()
    # Ambient light only: the backdrop (about 90) and the part (240) far apart everywhere.
    spec = replace(quiet, shadow_strength=0.0,
                   light=replace(quiet.light, intensity=0.0, ambient=2.0))
    renderer = RealisticRenderer(spec, 120, 100, 4000.0, 0, [])
    polygon = np.array([[30.0, 35.0], [30.0, 92.0], [88.0, 88.0], [84.0, 38.0]]) + offset
    image = renderer.render([Part('part', polygon, MATT)], 0.0, 0).astype(float)
    backdrop = renderer.render([], 0.0, 1).astype(float)
    colour = np.asarray(MATT.albedo) * spec.light.ambient
    contrast = (colour - backdrop)[..., 0]
    known = np.abs(contrast) > 50.0  # not the bright poster in the corner
    truth = area_coverage(polygon, 0, 0, 120, 100)
    assert known[truth > 0].all()
    alpha = (image - backdrop)[..., 0][known] / contrast[known]
    rounding = 0.5 / np.abs(contrast[known])  # both images are rounded to whole levels
    assert np.all(np.abs(alpha - truth[known]) <= 2 * rounding + 1e-6)


def test_shadows_and_highlights_change_no_pixel_of_the_part_and_none_beyond_its_shadow():
    spec = quiet_spec()
    finger = np.array([[40.0, 10.0], [40.0, 70.0], [60.0, 70.0], [60.0, 10.0]])
    shiny = replace(material('steel'), threads=0.0)
    part = Part('finger1', finger, shiny, gripper=True,
                axis=np.array([[50.0, 10.0], [50.0, 70.0]]), radius=10.0)

    def image(strength: float, specular: float) -> np.ndarray:
        renderer = RealisticRenderer(replace(spec, shadow_strength=strength), 120, 100, 4000.0,
                                     0, [])
        lit = replace(part, material=replace(shiny, specular=specular))
        return renderer.render([lit], 0.0, 0).astype(int)

    plain, shadowed, glossy = image(0.0, 0.0), image(0.6, 0.0), image(0.0, 200.0)
    inside = area_coverage(finger, 0, 0, 120, 100) == 1.0
    outside = area_coverage(finger, 0, 0, 120, 100) == 0.0
    np.testing.assert_array_equal(shadowed[inside], plain[inside])
    assert (shadowed[outside] <= plain[outside]).all()  # a shadow only darkens
    assert (shadowed[outside] < plain[outside] - 5).any()
    np.testing.assert_array_equal(glossy[outside], plain[outside])
    assert (glossy[inside] > plain[inside] + 20).any()


def test_distractors_stay_clear_of_everything_the_gripper_and_objects_can_reach():
    for name in ('touch', 'grasp_extract', 'slip'):
        for seed in range(6):
            world = World.from_scenario(name, seed, look='realistic')
            statics = [p for p in world.renderer.static_parts if p.name.startswith('distractor')]
            assert len(statics) == 2, f'{name} seed {seed}: {[p.name for p in statics]}'
            box = world._workspace_box()
            corners = np.array([[box[0], box[1]], [box[0], box[3]], [box[2], box[3]],
                                [box[2], box[1]]])
            for part in statics:
                assert not polygons_overlap(part.polygon, corners), (name, seed, part.name)
                _, _, x1, y1 = bounding_box(part.polygon)
                assert x1 <= world.projection.width and y1 <= world.projection.height


@pytest.mark.parametrize('kind', sorted(TEXTURES))
def test_textures_are_a_function_of_seed_and_stream(kind):
    a = texture(kind, (40, 60), 7, 1)
    np.testing.assert_array_equal(a, texture(kind, (40, 60), 7, 1))
    assert a.shape == (40, 60) and a.dtype == np.float32
    if kind != 'none':
        assert not np.array_equal(a, texture(kind, (40, 60), 8, 1))


def test_jpeg_in_the_scenario_compresses_the_frame():
    scenario = load_scenario('touch')
    jpeg = replace(scenario.realistic, sensor=replace(scenario.realistic.sensor, jpeg_quality=40))
    plain = World(replace(scenario, look='realistic')).step(DT)
    squeezed = World(replace(scenario, look='realistic', realistic=jpeg)).step(DT)
    difference = np.abs(plain.image.astype(int) - squeezed.image.astype(int))
    assert 0.5 < difference.mean() < 10.0


def scenario_text(extra: str) -> dict:
    import yaml

    with open(load_scenario('touch').source) as f:
        data = yaml.safe_load(f)
    data.update(yaml.safe_load(extra))
    return data


def test_the_scenario_chooses_the_look_and_its_settings():
    scenario = parse_scenario(scenario_text(
        'look: realistic\nrealistic: {light: {flicker: 0.1}, sensor: {jpeg_quality: 70}, '
        'shadows: {strength: 0.2}, distractors: false}'))
    assert scenario.look == 'realistic'
    assert scenario.realistic.light.flicker == 0.1
    assert scenario.realistic.sensor.jpeg_quality == 70
    assert scenario.realistic.shadow_strength == 0.2
    assert scenario.realistic.distractors is False
    assert isinstance(World(scenario).renderer, RealisticRenderer)


@pytest.mark.parametrize('extra, key', [
    ('look: shiny', 'look'),
    ('realistic: {sensor: {jpeg_quality: 101}}', 'jpeg_quality'),
    ('realistic: {light: {position: [0, 0, -1]}}', 'position'),
    ('realistic: {distractors: 3}', 'distractors'),
    ('realistic: {shadows: {darkness: 1}}', 'darkness'),
])
def test_a_bad_look_setting_is_refused_naming_its_key(extra, key):
    with pytest.raises(ScenarioError, match=key):
        parse_scenario(scenario_text(extra))


def test_a_bad_material_is_refused_naming_it():
    data = scenario_text('{}')
    data['objects']['block']['material'] = 'cheese'
    with pytest.raises(ScenarioError, match='material'):
        parse_scenario(data)


def test_world_refuses_an_unknown_look():
    with pytest.raises(ScenarioError, match='look'):
        World.from_scenario('touch', look='shiny')
