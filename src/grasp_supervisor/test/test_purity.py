"""Functional core, thin shell: only the node module may import ROS."""

from __future__ import annotations

import ast
from pathlib import Path

import grasp_supervisor

ROS_MODULES = ('rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'diagnostic_msgs',
               'std_srvs', 'builtin_interfaces', 'rcl_interfaces')


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name.split('.')[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split('.')[0])
    return names


def test_only_the_node_module_imports_ros():
    package = Path(grasp_supervisor.__file__).parent
    modules = sorted(package.glob('*.py'))
    assert len(modules) >= 9
    for path in modules:
        ros = _imports(path) & set(ROS_MODULES)
        if path.name == 'supervisor_node.py':
            assert 'rclpy' in ros
        else:
            assert not ros, f'{path.name} imports {ros}'
