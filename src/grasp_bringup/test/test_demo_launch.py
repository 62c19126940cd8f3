"""launch/demo.launch.py builds the demo's graph (needs ROS 2's ``launch``: not on PyPI, so
this is skipped here and runs on a ROS 2 install)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
import pytest

launch = pytest.importorskip('launch')
pytest.importorskip('launch_ros')


def load_description():
    path = Path(get_package_share_directory('grasp_bringup')) / 'launch' / 'demo.launch.py'
    spec = importlib.util.spec_from_file_location('demo_launch', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description()


@pytest.mark.parametrize('scenario', ['touch', 'grasp_extract', 'slip'])
def test_the_launch_file_starts_the_graph_of_the_plan(scenario, tmp_path):
    from launch.actions import OpaqueFunction
    from launch_ros.actions import Node

    description = load_description()
    arguments = {a.name: a for a in description.entities
                 if isinstance(a, launch.actions.DeclareLaunchArgument)}
    assert {'scenario', 'seed', 'record', 'bag', 'record_debug_image'} <= set(arguments)
    context = launch.LaunchContext()
    context.launch_configurations.update({
        'scenario': scenario, 'seed': '0', 'record': 'true', 'bag': str(tmp_path / 'bag'),
        'record_debug_image': 'false'})
    (graph,) = [e for e in description.entities if isinstance(e, OpaqueFunction)]
    actions = graph.execute(context)
    nodes = [a for a in actions if isinstance(a, Node)]
    executables = [n.node_executable for n in nodes]
    assert executables == ['bag_record', 'camera', 'driver', 'snake_tracker',
                           'contact_monitor', 'supervisor']
