"""What the demo starts: the scenarios, the graph of each, its command lines (no ROS graph)."""

from __future__ import annotations

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
import numpy as np
import pytest
import yaml

from fma_sim_camera.world import scenario_variant
from grasp_bringup.graph_options import DEFAULTS, OptionError, parse_options
from grasp_bringup.plan import (
    COMPRESSED_CAMERA_TOPIC,
    DEBUG_IMAGE_TOPIC,
    RAW_CAMERA_TOPIC,
    SCENARIOS,
    PlanError,
    build_plan,
    graph_environment,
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


SEPARATE = parse_options({'vision': 'separate'})


@pytest.mark.parametrize('scenario', SCENARIOS)
def test_every_node_gets_its_defaults_then_the_scenario_file(scenario, tmp_path):
    plan = build_plan(scenario, 0, share_of, tmp_path / 'bag', SEPARATE)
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
    assert plan.node('camera').parameters == {'seed': 0, 'look': 'flat'}
    assert plan.node('driver').parameters == {'backend': 'sim'}


@pytest.mark.parametrize('scenario', SCENARIOS)
def test_by_default_tracker_and_supervisor_are_one_process_with_both_nodes_files(scenario,
                                                                                   tmp_path):
    """vision_control gets the tracker's and the supervisor's files (each file's sections
    name their node), and the tracker's overrides scoped to the tracker node."""
    plan = build_plan(scenario, 0, share_of, tmp_path / 'bag')
    assert DEFAULTS.vision == 'one_process'
    assert [n.name for n in plan.nodes] == ['bag_record', 'camera', 'driver', 'vision_control']
    separate = build_plan(scenario, 0, share_of, tmp_path / 'bag', SEPARATE)
    vision = plan.node('vision_control')
    assert (vision.package, vision.executable) == ('grasp_bringup', 'vision_control')
    assert vision.params_files == (separate.node('snake_tracker').params_files[0],
                                   *separate.node('supervisor').params_files)
    assert vision.parameters == {f'snake_tracker:{k}': v for k, v in
                                 separate.node('snake_tracker').parameters.items()}
    assert plan.tracker_parameters() == separate.tracker_parameters() == \
        separate.node('snake_tracker').parameters
    arguments = vision.ros_arguments()
    overrides = [arguments[i + 1] for i, a in enumerate(arguments) if a == '-p']
    assert overrides and all(o.startswith('snake_tracker:') for o in overrides), overrides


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
    tracker = plan.tracker_parameters()
    assert {k: v for k, v in tracker.items() if k.endswith('.color_range')} == {
        f'{name}.color_range': ranges[name] for name in plan.objects}
    assert plan.node('camera').parameters == {'seed': 3, 'look': 'flat'}


def test_the_recorder_records_the_experiment_into_the_bag(tmp_path):
    plan = build_plan('touch', 0, share_of, tmp_path / 'bag')
    recorder = plan.node('bag_record')
    arguments = list(recorder.arguments)
    assert arguments[-4:] == ['--output', str(tmp_path / 'bag'), '--compression', 'lz4']
    topics = arguments[:-4]
    for topic in ('/snakes/finger1', '/snakes/block', '/snakes/status',
                  '/sim/ground_truth/finger1', '/sim/ground_truth/block', '/contacts',
                  '/fma/command', '/fma/state', '/supervisor/phase', '/supervisor/status'):
        assert topic in topics
    assert DEBUG_IMAGE_TOPIC not in topics
    assert plan.tracker_parameters()['publish_debug_image'] is False
    assert recorder.niceness == 0
    with_debug = build_plan('touch', 0, share_of, tmp_path / 'bag',
                            parse_options({'record_debug_image': 'true'}))
    assert DEBUG_IMAGE_TOPIC in with_debug.record_topics
    assert with_debug.tracker_parameters()['publish_debug_image'] is True


def test_the_camera_is_recorded_compressed_unless_raw_is_asked_for(tmp_path):
    """Raw frames (900 KB each) made 800 MB a demo run; the camera's JPEG stream is the
    default, the raw frames on request. The tracker takes the raw frames either way."""
    plan = build_plan('touch', 0, share_of, tmp_path / 'bag')
    assert plan.camera_topic == COMPRESSED_CAMERA_TOPIC
    assert COMPRESSED_CAMERA_TOPIC in plan.record_topics
    assert RAW_CAMERA_TOPIC not in plan.record_topics
    assert COMPRESSED_CAMERA_TOPIC in plan.node('bag_record').arguments
    raw = build_plan('touch', 0, share_of, tmp_path / 'bag', parse_options({'record_raw': '1'}))
    assert raw.camera_topic == RAW_CAMERA_TOPIC
    assert RAW_CAMERA_TOPIC in raw.record_topics
    assert COMPRESSED_CAMERA_TOPIC not in raw.record_topics
    assert raw.record_topics[1:] == plan.record_topics[1:]  # the rest is the same
    tracker = section(share_of('grasp_vision_snakes') / 'config' / 'snake_tracker.yaml',
                      'snake_tracker')
    assert tracker.get('image_transport', 'raw') == 'raw'


def test_command_lines_are_the_executables_with_arguments_and_parameters(tmp_path):
    plan = build_plan('touch', 0, share_of, tmp_path / 'bag',
                      parse_options({'compression': 'zstd', 'recorder_nice': '7'}))
    commands = plan.commands(lambda package, exe: Path('/prefix/lib') / package / exe)
    assert list(commands) == [spec.name for spec in plan.nodes]
    assert commands['bag_record'][:4] == ['nice', '-n', '7', '/prefix/lib/grasp_bags/bag_record']
    assert commands['bag_record'][-2:] == ['--compression', 'zstd']
    real_time = build_plan('touch', 0, share_of, tmp_path / 'bag',
                           parse_options({'recorder_priority': '5'}))
    assert real_time.node('bag_record').arguments[-2:] == ('--realtime-priority', '5')
    camera = plan.node('camera')
    assert commands['camera'] == ['/prefix/lib/fma_sim_camera/camera', '--ros-args',
                                  '--params-file', str(camera.params_files[0]),
                                  '--params-file', str(camera.params_files[1]),
                                  '-p', 'seed:=0', '-p', 'look:=flat']


def test_choices_are_parsed_from_text_with_one_clear_error():
    written = {'compression': 'lz4', 'recorder_nice': '0', 'record_raw': 'false',
               'record_debug_image': 'false'}
    assert parse_options(written) == DEFAULTS
    assert parse_options({'record_raw': 'True', 'recorder_nice': '19'}).record_raw is True
    assert parse_options({'recorder_priority': '0'}).recorder_priority == 0
    for values, message in (({'compression': 'gzip'}, 'compression: .gzip. is not one of'),
                            ({'recorder_nice': 'x'}, 'recorder_nice: .x. is not a whole'),
                            ({'recorder_nice': '-1'}, 'outside 0-19'),
                            ({'recorder_priority': '100'}, 'recorder_priority: 100 is '
                             'outside 0-99'),
                            ({'record_raw': 'maybe'}, 'record_raw: .maybe. is not true'),
                            ({'compresion': 'lz4'}, 'unknown choice compresion')):
        with pytest.raises(OptionError, match=message):
            parse_options(values)


def test_the_graph_environment_keeps_dds_local_unless_the_user_says_otherwise():
    profile = share_of('grasp_bringup') / 'config' / 'fastdds_shm.xml'
    added = graph_environment(share_of, {'PATH': '/bin'})
    assert added == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                     'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
                     'FASTRTPS_DEFAULT_PROFILES_FILE': str(profile),
                     'FASTDDS_DEFAULT_PROFILES_FILE': str(profile)}
    mine = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'FASTDDS_DEFAULT_PROFILES_FILE': '/x.xml',
            'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}
    assert graph_environment(share_of, mine) == {}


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
    """One default for both (the launch file takes the same graph options as the demo): lz4."""
    from grasp_bags import bag_record
    from grasp_bringup import demo

    demo_default = demo.parser().parse_args([]).compression
    recorder_default = bag_record.parser().parse_args(['/t', '-o', 'bag']).compression
    assert demo_default == recorder_default == 'lz4'


def test_the_realistic_look_gives_the_tracker_outlines_and_the_histogram_model(tmp_path):
    """In the realistic look no part has a colour a user could name: the camera is told the
    look, and the tracker gets each part's outline at rest and the histogram model (the
    scenario file's colour ranges would otherwise choose the paper's HSV box)."""
    from fma_sim_camera.world import World

    flat = build_plan('grasp_extract', 0, share_of, tmp_path / 'bag')
    assert flat.node('camera').parameters['look'] == 'flat'
    assert not any(key.endswith('.polygon') for key in flat.tracker_parameters())
    plan = build_plan('grasp_extract', 0, share_of, tmp_path / 'bag',
                      parse_options({'look': 'realistic'}))
    assert plan.node('camera').parameters['look'] == 'realistic'
    tracker = plan.tracker_parameters()
    truth = World.from_scenario('grasp_extract', 0).truth()
    for name in ('finger1', 'finger2', 'bolt'):
        assert tracker[f'{name}.appearance'] == 'histogram'
        outline = np.array(tracker[f'{name}.polygon']).reshape(-1, 2)
        np.testing.assert_allclose(outline, truth[name], atol=0.006)
    with pytest.raises(OptionError, match='look'):
        parse_options({'look': 'shiny'})


def test_grasp_dds_profile_chooses_the_multi_host_profile():
    added = graph_environment(share_of, {'GRASP_DDS_PROFILE': 'multi_host'})
    profile = share_of('grasp_bringup') / 'config' / 'fastdds_multihost.xml'
    assert profile.is_file()
    assert added['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(profile)
    assert added['FASTDDS_DEFAULT_PROFILES_FILE'] == str(profile)
    assert added['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'  # discovery is set apart
    with pytest.raises(ValueError, match="GRASP_DDS_PROFILE='two_hosts': choose one of "
                                         'single_host, multi_host'):
        graph_environment(share_of, {'GRASP_DDS_PROFILE': 'two_hosts'})


def test_the_demo_refuses_an_unknown_profile_choice_before_starting_anything(
        tmp_path, monkeypatch, capsys):
    from grasp_bringup.demo import main

    monkeypatch.setenv('GRASP_DDS_PROFILE', 'two_hosts')
    monkeypatch.delenv('FASTRTPS_DEFAULT_PROFILES_FILE', raising=False)
    monkeypatch.delenv('FASTDDS_DEFAULT_PROFILES_FILE', raising=False)
    assert main(['--scenario', 'touch', '--output', str(tmp_path / 'runs')]) == 2
    assert "GRASP_DDS_PROFILE='two_hosts': choose one of single_host, multi_host" in \
        capsys.readouterr().err
    assert not (tmp_path / 'runs').exists()


@pytest.mark.parametrize('vision', ['one_process', 'separate'])
def test_realtime_gives_every_process_of_the_graph_its_fifo_priority(vision, tmp_path):
    """All or none: a real-time process waiting on a starved normal one stalls."""
    plan = build_plan('grasp_extract', 0, share_of, tmp_path / 'bag',
                      parse_options({'realtime': 'true', 'vision': vision}))
    for spec in plan.nodes:
        if spec.name == 'bag_record':
            assert spec.arguments[-2:] == ('--realtime-priority', '5')
        else:
            assert spec.parameters['realtime_priority'] == {
                'camera': 15, 'driver': 30}.get(spec.name, 20), spec.name
    plain = build_plan('grasp_extract', 0, share_of, tmp_path / 'bag')
    assert not any('realtime_priority' in spec.parameters for spec in plain.nodes)
    assert '--realtime-priority' not in plain.node('bag_record').arguments
