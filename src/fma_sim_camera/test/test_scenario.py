"""Scenario files: the shipped ones, clear errors for bad ones, seeded variants."""

from __future__ import annotations

import colorsys
import copy
from pathlib import Path

import pytest
import yaml

from fma_sim_camera.scenario import (
    ScenarioError,
    available_scenarios,
    load_scenario,
    parse_scenario,
    scenario_path,
)
from fma_sim_camera.world import World, scenario_variant

SHIPPED = ('touch', 'grasp_extract', 'slip')


def raw(name: str) -> dict:
    return yaml.safe_load(scenario_path(name).read_text())


def write(tmp_path: Path, data: dict, name: str = 'custom.yaml') -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_shipped_scenarios_are_installed_and_valid():
    assert set(SHIPPED) <= set(available_scenarios())
    for name in SHIPPED:
        path = scenario_path(name)
        assert path.parts[-2:] == ('scenarios', f'{name}.yaml')
        assert 'share/fma_sim_camera/scenarios' in path.as_posix()
        scenario = load_scenario(name)
        assert scenario.name == name
        World(scenario)  # its geometry is consistent


def test_shipped_scenarios_have_the_parts_the_system_expects():
    touch = load_scenario('touch')
    assert touch.tracked_names == ('finger1', 'block')
    assert touch.object('block').kind == 'fixed'
    grasp = load_scenario('grasp_extract')
    slip = load_scenario('slip')
    for scenario in (grasp, slip):
        assert scenario.tracked_names == ('finger1', 'finger2', 'bolt')
        assert scenario.object('bolt').kind == 'free'
    # The slip bolt is heavier and more slippery.
    assert slip.object('bolt').mass > grasp.object('bolt').mass
    assert slip.object('bolt').friction < grasp.object('bolt').friction


def test_parts_are_big_enough_and_distinctly_coloured():
    for name in SHIPPED:
        scenario = load_scenario(name)
        s = scenario.camera.pixels_per_metre
        for finger in scenario.fingers:
            assert 2 * finger.radius * s >= 25
        for obj in scenario.objects:
            assert min(obj.size) * s >= 40
        hues = [colorsys.rgb_to_hsv(*(c / 255 for c in color))
                for color in scenario.colors.values()]
        assert all(sat >= 0.5 for _, sat, _ in hues)
        for i, (hue_a, _, _) in enumerate(hues):
            for hue_b, _, _ in hues[i + 1:]:
                assert abs((360 * (hue_a - hue_b) + 180) % 360 - 180) >= 30


def test_load_by_path(tmp_path):
    data = raw('touch')
    data['name'] = 'mine'
    scenario = load_scenario(write(tmp_path, data))
    assert scenario.name == 'mine'
    assert scenario.source.endswith('custom.yaml')


@pytest.mark.parametrize(('change', 'message'), [
    (lambda d: d['fingers']['finger1'].update(colour=[1, 2, 3]),
     r"fingers\.finger1: unknown key\(s\) 'colour'"),
    (lambda d: d['objects']['block'].update(color=[300, 0, 0]),
     r'objects\.block\.color: must be \[r, g, b\]'),
    (lambda d: d['objects']['block'].update(color=[200, 60, 60]),
     r'finger1 and block have hues 0° apart'),
    (lambda d: d['objects']['block'].update(color=[120, 120, 120]),
     r'block\.color: .* must be a saturated colour'),
    (lambda d: d['render'].update(background_top=[200, 20, 20]),
     r'render\.background_top: .* must be neutral'),
    (lambda d: d['objects']['block'].update(center=[-0.02, -0.01]),
     r'finger1 at rest overlaps block'),
    (lambda d: d['objects']['block'].update(center=[0.09, -0.018]),
     r'block is not entirely inside'),
    (lambda d: d['finger_defaults']['strain'].update(max_strain=0.2),
     r'bends up to 172°.*at most 90°'),
    (lambda d: d['objects']['block'].update(kind='floating'),
     r"objects\.block\.kind: must be one of fixed, free"),
    (lambda d: d['fingers'].update(finger7=copy.deepcopy(d['fingers']['finger1'])),
     r'fingers\.finger7: finger names are finger1, finger2, finger3'),
    (lambda d: d['arm'].update(z_range=[0.01, 0.02]),
     r'arm\.z_range: must contain 0'),
    (lambda d: d['camera'].update(pixels_per_metre='many'),
     r'camera\.pixels_per_metre: must be a number'),
    (lambda d: d.pop('arm'), r'arm: missing'),
])
def test_a_bad_scenario_gets_one_clear_error(tmp_path, change, message):
    data = raw('touch')
    change(data)
    path = write(tmp_path, data)
    with pytest.raises(ScenarioError, match=message):
        World.from_scenario(str(path))


def test_a_free_object_must_stand_on_the_table():
    data = raw('grasp_extract')
    data['objects']['bolt']['center'] = [0.0, -0.03]
    with pytest.raises(ScenarioError, match=r'bolt: its bottom .* is below the table top'):
        parse_scenario(data, 'test')


def test_missing_and_unreadable_scenarios(tmp_path):
    with pytest.raises(ScenarioError, match=r"no scenario named 'nope'; known: .*touch"):
        load_scenario('nope')
    with pytest.raises(ScenarioError, match='does not exist'):
        load_scenario(str(tmp_path / 'absent.yaml'))
    broken = tmp_path / 'broken.yaml'
    broken.write_text('name: [unclosed\n')
    with pytest.raises(ScenarioError, match='not valid YAML'):
        load_scenario(str(broken))
    with pytest.raises(ScenarioError, match='must be a mapping'):
        parse_scenario(['a', 'list'], 'test')
    with pytest.raises(ScenarioError, match='no scenario given'):
        load_scenario('')


def test_calibration_curve_in_a_scenario(tmp_path):
    data = raw('touch')
    data['fingers']['finger1']['strain'] = {
        'max_strain': 0.1, 'curve': {'pressure_pa': [0, 100000, 200000],
                                     'strain': [0.0, 0.06, 0.09]}}
    scenario = load_scenario(write(tmp_path, data))
    model = scenario.finger('finger1').strain.model()
    assert float(model.strain(50e3)) == pytest.approx(0.03)
    data['fingers']['finger1']['strain']['curve']['strain'] = [0.0, 0.06, 0.05]
    with pytest.raises(ScenarioError, match='strictly increasing'):
        load_scenario(write(tmp_path, data, 'bad_curve.yaml'))


def test_seed_zero_is_the_scenario_as_written():
    assert scenario_variant('grasp_extract', 0) == load_scenario('grasp_extract')


def test_variants_are_reproducible_and_differ_between_seeds():
    for name in SHIPPED:
        base = load_scenario(name)
        a = scenario_variant(name, 3)
        assert a == scenario_variant(name, 3)
        b = scenario_variant(name, 4)
        assert a != b and a != base
        assert a.seed == 3
        moved = [o.center != ob.center or o.size != ob.size
                 for o, ob in zip(a.objects, base.objects, strict=True)]
        assert all(moved)
        assert a.colors != base.colors
        low, high = base.randomization.noise_std
        assert low <= a.render.noise_std <= high


def test_every_variant_is_a_usable_world():
    for name in SHIPPED:
        for seed in range(1, 13):
            world = World.from_scenario(name, seed=seed)
            frame = world.step(1 / 30)
            assert set(frame.truth) == set(world.tracked_names)
            bolt = [o for o in world.scenario.objects if o.kind == 'free']
            for obj in bolt:  # free objects still stand on the table
                bottom = obj.center[1] - obj.size[1] / 2
                assert bottom == pytest.approx(world.scenario.table.top)
