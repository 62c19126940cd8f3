"""What the demo starts: the scenarios, the graph of each, its command lines (no ROS graph)."""

from __future__ import annotations

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
import pytest
import yaml

from fma_sim_camera.world import scenario_variant
from grasp_bringup.plan import (
    DEBUG_IMAGE_TOPIC,
    SCENARIOS,
    PlanError,
    build_plan,
    ros_arguments,
    scenario_names,
)


def share_of(package: str) -> Path:
    return Path(get_package_share_directory(package))


def section(path: Path, node: str) -> dict:
    return yaml.safe_load(path.read_text()).get(node, {}).get('ros__parameters', {})


def test_default_is_touch_then_grasp_extract_and_a_name_runs_only_that():
    assert scenario_names(None) == ('touch', 'grasp_extract')
    assert scenario_names('slip') == ('slip',)
    assert scenario_names('all') == SCENARIOS
    assert scenario_names('slip, touch') == ('slip', 'touch')
    with pytest.raises(PlanError, match='unknown scenario bogus: choose from touch'):
        scenario_names('touch,bogus')


@pytest.mark.parametrize('scenario', SCENARIOS)
def test_every_node_gets_its_defaults_then_the_scenario_file(scenario, tmp_path):
    plan = build_plan(scenario, 0, share_of, tmp_path / 'bag')
    assert [n.name for n in plan.nodes] == ['bag_record', 'camera', 'driver', 'snake_tracker',
                                            'contact_monitor', 'supervisor']
    mine = share_of('grasp_bringup') / 'config' / f'{scenario}.yaml'
    for spec in plan.nodes[1:]:
        assert spec.params_files[-1] == mine, spec.name
        assert all(p.is_file() for p in spec.params_files), spec.name
    supervisor = plan.node('supervisor').params_files
    assert [p.name for p in supervisor] == ['supervisor.yaml', f'{scenario}.yaml',
                                            f'{scenario}.yaml']
    assert section(mine, 'camera')['scenario'] == scenario
    assert plan.node('camera').parameters == {'seed': 0}
    assert plan.node('driver').parameters == {'backend': 'sim'}


@pytest.mark.parametrize('scenario', SCENARIOS)
def test_the_scenario_file_tracks_what_the_simulator_renders(scenario, tmp_path):
    """The colour ranges of the file are the simulator's (seed 0), for every part, and the
    supervisor's fingers and target are among the tracked objects."""
    mine = share_of('grasp_bringup') / 'config' / f'{scenario}.yaml'
    world = scenario_variant(scenario, 0)
    tracker = section(mine, 'snake_tracker')
    assert tuple(tracker['objects']) == world.tracked_names
    for name, colour_range in world.color_ranges().items():
        assert tracker[name]['color_range'] == colour_range, name
    assert tuple(section(mine, 'contact_monitor')['objects']) == world.tracked_names
    supervisor = section(share_of('grasp_supervisor') / 'config' / f'{scenario}.yaml',
                         'supervisor')
    needed = {supervisor.get('touch.finger'), supervisor.get('touch.target'),
              supervisor.get('grasp.target'), *supervisor.get('grasp.fingers', [])} - {None}
    assert needed <= set(world.tracked_names)
    plan = build_plan(scenario, 0, share_of, tmp_path / 'bag')
    assert plan.objects == world.tracked_names


def test_a_randomised_variant_gets_its_own_colours(tmp_path):
    plan = build_plan('grasp_extract', 3, share_of, tmp_path / 'bag')
    ranges = scenario_variant('grasp_extract', 3).color_ranges()
    tracker = plan.node('snake_tracker').parameters
    assert {k: v for k, v in tracker.items() if k.endswith('.color_range')} == {
        f'{name}.color_range': ranges[name] for name in plan.objects}
    assert plan.node('camera').parameters == {'seed': 3}


def test_the_recorder_records_the_experiment_into_the_bag(tmp_path):
    plan = build_plan('touch', 0, share_of, tmp_path / 'bag', compression='lz4',
                      recorder_niceness=5)
    recorder = plan.node('bag_record')
    arguments = list(recorder.arguments)
    assert arguments[-4:] == ['--output', str(tmp_path / 'bag'), '--compression', 'lz4']
    topics = arguments[:-4]
    for topic in ('/camera/image_raw', '/snakes/finger1', '/snakes/block', '/snakes/status',
                  '/sim/ground_truth/finger1', '/sim/ground_truth/block', '/contacts',
                  '/fma/command', '/fma/state', '/supervisor/phase', '/supervisor/status'):
        assert topic in topics
    assert DEBUG_IMAGE_TOPIC not in topics
    assert plan.node('snake_tracker').parameters['publish_debug_image'] is False
    assert recorder.niceness == 5
    with_debug = build_plan('touch', 0, share_of, tmp_path / 'bag', record_debug_image=True)
    assert DEBUG_IMAGE_TOPIC in with_debug.record_topics
    assert with_debug.node('snake_tracker').parameters['publish_debug_image'] is True


def test_bad_requests_get_one_clear_error(tmp_path):
    with pytest.raises(PlanError, match='unknown scenario'):
        build_plan('juggle', 0, share_of, tmp_path / 'bag')
    with pytest.raises(PlanError, match='--seed -1'):
        build_plan('touch', -1, share_of, tmp_path / 'bag')
    with pytest.raises(PlanError, match=r'touch\.yaml: missing'):
        build_plan('touch', 0, lambda package: tmp_path / package, tmp_path / 'bag')


def test_command_line_parameters_are_yaml_values():
    args = ros_arguments({'seed': 3, 'autostart': True, 'objects': ['a', 'b'], 'r': [1, 2.5]},
                         [Path('/x/a.yaml')])
    assert args == ['--ros-args', '--params-file', '/x/a.yaml', '-p', 'seed:=3',
                    '-p', 'autostart:=true', '-p', 'objects:=[a, b]', '-p', 'r:=[1, 2.5]']
    assert ros_arguments() == []


def test_the_demo_and_bag_record_compress_recordings_alike():
    """One default for both (and so for the launch file, which passes bag_record's): lz4."""
    from grasp_bags import bag_record
    from grasp_bringup import demo

    demo_default = demo.parser().parse_args([]).compression
    recorder_default = bag_record.parser().parse_args(['/t', '-o', 'bag']).compression
    assert demo_default == recorder_default == 'lz4'
