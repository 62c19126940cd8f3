"""launch/demo.launch.py starts what ``demo`` starts: the same command lines, choices and
environment, from the same plan.

The launched graph once dropped frames that the demo's did not: the launch file started the
recorder without ``--compression`` (then zstd) where the demo passed lz4. Here the launch
file is run three ways: with ROS 2's ``launch`` where it is installed (not on PyPI: skipped
here); with a minimal stand-in for ``launch`` that records the actions it is given (so its
logic runs everywhere); and read as source (its node list and arguments come from the plan).
"""

from __future__ import annotations

import ast
import importlib.util
import os
from pathlib import Path
import sys
import types

from ament_index_python.packages import get_package_share_directory
import pytest

from grasp_bringup import demo
from grasp_bringup.graph_options import CHOICES, from_arguments
from grasp_bringup.plan import SCENARIOS, build_plan, graph_environment
from grasp_bringup.processes import installed_executable

OWN_ARGUMENTS = {'scenario', 'seed', 'record', 'bag'}


def share_of(package: str) -> Path:
    return Path(get_package_share_directory(package))


def installed_launch_file() -> Path:
    return share_of('grasp_bringup') / 'launch' / 'demo.launch.py'


def load_module(path: Path):
    spec = importlib.util.spec_from_file_location('demo_launch', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def demo_commands(scenario: str, bag: Path, *options: str) -> dict[str, list[str]]:
    """The command lines ``demo --scenario SCENARIO OPTIONS`` starts (its bag at ``bag``)."""
    args = demo.parser().parse_args(['--scenario', scenario, *options])
    plan = build_plan(scenario, args.seed, share_of, bag, from_arguments(args))
    return plan.commands(installed_executable)


# ------------------------------------------------------------------ a stand-in for launch
class _Action:
    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class _DeclareLaunchArgument(_Action):
    @property
    def name(self) -> str:
        return self.args[0]


class _OpaqueFunction(_Action):
    def execute(self, context):
        return self.kwargs['function'](context)


class _LaunchConfiguration:
    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context) -> str:
        return context.launch_configurations[self.name]


class _LaunchDescription:
    def __init__(self, entities) -> None:
        self.entities = list(entities)


@pytest.fixture
def fake_launch(monkeypatch):
    """``launch``, ``launch.actions`` and ``launch.substitutions`` with the few names the
    launch file uses, each recording what it was given."""
    root = types.ModuleType('launch')
    root.LaunchDescription = _LaunchDescription
    actions = types.ModuleType('launch.actions')
    actions.DeclareLaunchArgument = _DeclareLaunchArgument
    actions.OpaqueFunction = _OpaqueFunction
    actions.ExecuteProcess = type('ExecuteProcess', (_Action,), {})
    actions.LogInfo = type('LogInfo', (_Action,), {})
    substitutions = types.ModuleType('launch.substitutions')
    substitutions.LaunchConfiguration = _LaunchConfiguration
    root.actions, root.substitutions = actions, substitutions
    for name, module in (('launch', root), ('launch.actions', actions),
                         ('launch.substitutions', substitutions)):
        monkeypatch.setitem(sys.modules, name, module)
    return actions


def fake_launch_processes(actions_module, overrides: dict[str, str]) -> dict[str, _Action]:
    """Run the installed launch file with the defaults it declares and ``overrides``."""
    description = load_module(installed_launch_file()).generate_launch_description()
    declared = {e.name: e for e in description.entities
                if isinstance(e, _DeclareLaunchArgument)}
    context = types.SimpleNamespace(launch_configurations={
        name: argument.kwargs['default_value'] for name, argument in declared.items()})
    context.launch_configurations.update(overrides)
    (graph,) = [e for e in description.entities if isinstance(e, _OpaqueFunction)]
    processes = [a for a in graph.execute(context)
                 if isinstance(a, actions_module.ExecuteProcess)]
    return {p.kwargs['name']: p for p in processes}


def test_the_launch_file_declares_every_choice_with_the_demos_default(fake_launch):
    description = load_module(installed_launch_file()).generate_launch_description()
    declared = {e.name: e.kwargs for e in description.entities
                if isinstance(e, _DeclareLaunchArgument)}
    assert set(declared) == OWN_ARGUMENTS | {c.name for c in CHOICES}
    defaults = vars(demo.parser().parse_args([]))
    for choice in CHOICES:
        assert declared[choice.name]['default_value'] == choice.default
        assert str(defaults[choice.name]).lower() == choice.default, choice.name
    assert sorted(declared['compression']['choices']) == ['lz4', 'none', 'zstd']


@pytest.mark.parametrize('scenario', SCENARIOS)
def test_launch_and_demo_start_the_same_command_lines(fake_launch, scenario, tmp_path):
    bag = tmp_path / 'bag'
    launched = fake_launch_processes(fake_launch, {'scenario': scenario, 'bag': str(bag)})
    expected = demo_commands(scenario, bag)
    assert {name: p.kwargs['cmd'] for name, p in launched.items()} == expected
    assert list(launched) == list(expected)  # in the same order
    recorder = expected['bag_record']
    assert recorder[recorder.index('--compression') + 1] == 'lz4'
    for process in launched.values():
        assert process.kwargs['additional_env'] == graph_environment(share_of, os.environ)
        assert process.kwargs['sigterm_timeout'] == '8.0'


def test_every_choice_reaches_launch_and_demo_alike(fake_launch, tmp_path):
    bag = tmp_path / 'bag'
    launched = fake_launch_processes(fake_launch, {
        'scenario': 'slip', 'seed': '2', 'bag': str(bag), 'compression': 'zstd',
        'recorder_nice': '5', 'record_raw': 'true', 'record_debug_image': 'true',
        'look': 'realistic', 'vision': 'separate'})
    expected = demo_commands('slip', bag, '--seed', '2', '--compression', 'zstd',
                             '--recorder-nice', '5', '--record-raw', '--record-debug-image',
                             '--look', 'realistic', '--vision', 'separate')
    assert {name: p.kwargs['cmd'] for name, p in launched.items()} == expected
    recorder = expected['bag_record']
    assert recorder[:3] == ['nice', '-n', '5']
    assert '/camera/image_raw' in recorder and '/snakes/debug_image' in recorder
    assert '/camera/image_raw/compressed' not in recorder
    assert 'publish_debug_image:=true' in expected['snake_tracker']
    assert 'look:=realistic' in expected['camera']
    assert 'bolt.appearance:=histogram' in expected['snake_tracker']


def test_without_recording_the_launch_file_starts_the_rest(fake_launch, tmp_path):
    launched = fake_launch_processes(fake_launch, {'record': 'false',
                                                   'bag': str(tmp_path / 'bag')})
    assert list(launched) == ['camera', 'driver', 'vision_control']
    assert not (tmp_path / 'bag').exists()


def test_the_one_process_graph_reaches_launch_and_demo_alike(fake_launch, tmp_path):
    bag = tmp_path / 'bag'
    launched = fake_launch_processes(fake_launch, {'bag': str(bag), 'look': 'realistic'})
    expected = demo_commands('touch', bag, '--look', 'realistic')
    assert {name: p.kwargs['cmd'] for name, p in launched.items()} == expected
    assert list(expected) == ['bag_record', 'camera', 'driver', 'vision_control']
    assert 'snake_tracker:block.appearance:=histogram' in expected['vision_control']


def test_the_launch_file_takes_its_nodes_and_arguments_from_the_plan():
    """Read as source: no node, executable or recorder option of its own."""
    tree = ast.parse(installed_launch_file().read_text())
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                and node.module in ('grasp_bringup.plan', 'grasp_bringup.graph_options')
                for alias in node.names}
    assert {'build_plan', 'graph_environment', 'CHOICES', 'parse_options'} <= imported
    calls = {node.func.attr for node in ast.walk(tree)
             if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)}
    assert 'commands' in calls  # plan.commands(installed_executable)
    names = {node.func.id for node in ast.walk(tree)
             if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)}
    assert 'Node' not in names and 'ExecuteProcess' in names
    strings = {node.value for node in ast.walk(tree)
               if isinstance(node, ast.Constant) and isinstance(node.value, str)}
    for own in ('camera', 'driver', 'snake_tracker', 'contact_monitor', 'supervisor',
                'vision_control', 'lz4',
                'zstd', '--compression', '/camera/image_raw', 'FASTRTPS_DEFAULT_PROFILES_FILE'):
        assert own not in strings, own
    loops = [node for node in ast.walk(tree) if isinstance(node, ast.comprehension)
             and isinstance(node.iter, ast.Name) and node.iter.id == 'CHOICES']
    assert loops, 'the launch arguments are not declared from CHOICES'


# ------------------------------------------------------------------ with ROS 2's launch
@pytest.mark.parametrize('scenario', SCENARIOS)
def test_with_ros2_launch_the_graph_is_the_demos(scenario, tmp_path):
    launch = pytest.importorskip('launch')
    from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
    from launch.utilities import perform_substitutions

    description = load_module(installed_launch_file()).generate_launch_description()
    arguments = {a.name: a for a in description.entities
                 if isinstance(a, DeclareLaunchArgument)}
    assert set(arguments) == OWN_ARGUMENTS | {c.name for c in CHOICES}
    context = launch.LaunchContext()
    context.launch_configurations.update(
        {name: perform_substitutions(context, a.default_value) for name, a in arguments.items()})
    context.launch_configurations.update({'scenario': scenario, 'bag': str(tmp_path / 'bag')})
    (graph,) = [e for e in description.entities if isinstance(e, OpaqueFunction)]
    processes = [a for a in graph.execute(context) if isinstance(a, ExecuteProcess)]
    commands = {}
    for process in processes:
        described = getattr(process, 'process_description', process)
        commands[perform_substitutions(context, described.name)] = [
            perform_substitutions(context, part) for part in described.cmd]
    assert commands == demo_commands(scenario, tmp_path / 'bag')
