"""The package boundaries of docs/architecture.md hold in the code, not only on paper.

* No package imports another package's private (underscore) modules or names.
* The supervisor depends on no vision code; the pure packages and module groups import no ROS.
* Shared infrastructure lives in one place: the polygon geometry and the collision distance,
  the chamber names, stamp arithmetic and the DDS environment are defined in grasp_common
  only, and the other packages import them from there.
"""

from __future__ import annotations

import ast
from pathlib import Path
import re

import pytest

WORKSPACE = Path(__file__).resolve().parents[3]
PACKAGES = sorted(p.parent.name for p in (WORKSPACE / 'src').glob('*/package.xml'))
ROS_MODULE = re.compile(r'^(rclpy|launch|launch_ros|ament_index_python|rosidl_.*|.*_msgs|.*_srvs|'
                        r'.*_interfaces)$')
# Module groups that must stay free of ROS: the algorithms and codecs ("functional core").
PURE = (
    'grasp_common/grasp_common',
    'grasp_vision_snakes/grasp_vision_snakes/algorithm',
    'fma_gripper_driver/fma_gripper_driver/protocol',
    'grasp_runtime/grasp_runtime/parameter_spec.py',
)


def _sources(package: str, tests: bool = True) -> list[Path]:
    root = WORKSPACE / 'src' / package
    return [p for p in sorted(root.rglob('*.py'))
            if p.name != 'setup.py' and (tests or 'test' not in p.relative_to(root).parts[:1])]


def _imports(path: Path) -> list[tuple[str, tuple[str, ...]]]:
    """(module, imported names) of every absolute import in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found += [(alias.name, ()) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.module, tuple(alias.name for alias in node.names)))
    return found


def _definitions(path: Path) -> set[str]:
    """Names a module defines at its top level (functions, classes, assignments)."""
    names = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


@pytest.mark.parametrize('package', PACKAGES)
def test_no_package_imports_another_packages_private_modules_or_names(package):
    offences = []
    for path in _sources(package):
        for module, names in _imports(path):
            top = module.split('.')[0]
            if top not in PACKAGES or top == package:
                continue
            private = [part for part in module.split('.')[1:] if part.startswith('_')]
            private += [name for name in names if name.startswith('_')]
            if private:
                offences.append(f'{path.relative_to(WORKSPACE)}: {module} {private}')
    assert not offences, '\n'.join(offences)


def test_the_supervisor_depends_on_no_vision_code():
    for path in _sources('grasp_supervisor'):
        modules = {module.split('.')[0] for module, _ in _imports(path)}
        assert 'grasp_vision_snakes' not in modules, path
    manifest = (WORKSPACE / 'src' / 'grasp_supervisor' / 'package.xml').read_text()
    assert 'grasp_vision_snakes' not in manifest


@pytest.mark.parametrize('group', PURE)
def test_pure_module_groups_import_no_ros(group):
    root = WORKSPACE / 'src' / group
    paths = [root] if root.suffix == '.py' else sorted(root.rglob('*.py'))
    assert paths
    for path in paths:
        ros = {m for m, _ in _imports(path) if ROS_MODULE.match(m.split('.')[0])}
        assert not ros, f'{path.relative_to(WORKSPACE)} imports {sorted(ros)}'


def test_grasp_common_depends_on_no_other_workspace_package():
    for path in _sources('grasp_common'):
        others = {m.split('.')[0] for m, _ in _imports(path)} & (set(PACKAGES) - {'grasp_common'})
        assert not others, f'{path.relative_to(WORKSPACE)} imports {sorted(others)}'


# Names that only grasp_common may define: the geometry, chambers, pairs, stamps, DDS setup.
SHARED = {
    'polygons': {'as_polygon', 'signed_area', 'centroid', 'object_on_left', 'points_in_polygon',
                 'segments_intersect', 'bounding_box', 'boxes_apart', 'InvalidPolygonError'},
    'collision': {'polygons_overlap', 'outline_distance', 'snake_distance', 'closest_points',
                  'point_to_segment_distances', 'polygon_distance', 'edges_intersect',
                  'points_inside'},
    'chambers': {'CHAMBER_NAMES', 'CHAMBERS', 'CHAMBER_SUFFIXES', 'CHAMBER_INDEX', 'FINGERS',
                 'FINGER_NAMES', 'chambers_of', 'finger_of'},
    'contact_pairs': {'PAIR_SEPARATOR', 'pair_name', 'pair_key'},
    'stamps': {'stamp_to_ns', 'ns_to_sec_nanosec', 'stamp_ns'},
    'dds': {'apply_dds_defaults', 'reserved_domain_id', 'reserve_domain_id', 'domain_id',
            'graph_domain', 'default_fastdds_profile'},
}


@pytest.mark.parametrize('concept', sorted(SHARED))
def test_shared_infrastructure_is_defined_once_in_grasp_common(concept):
    names = SHARED[concept]
    home = WORKSPACE / 'src' / 'grasp_common' / 'grasp_common' / f'{concept}.py'
    assert _definitions(home) & names, f'{home} defines none of {sorted(names)}'
    elsewhere = []
    for package in PACKAGES:
        for path in _sources(package, tests=False):
            if path == home:
                continue
            duplicated = _definitions(path) & names
            if duplicated:
                elsewhere.append(f'{path.relative_to(WORKSPACE)}: {sorted(duplicated)}')
    assert not elsewhere, f'{concept} defined outside grasp_common:\n' + '\n'.join(elsewhere)


def test_no_stamp_arithmetic_outside_grasp_common():
    """sec * 1e9 + nanosec, written by hand, is how five copies of it came about."""
    pattern = re.compile(r'\.sec\s*\*\s*(1_000_000_000|10\s*\*\*\s*9|1e9)')
    offences = []
    for package in PACKAGES:
        for path in _sources(package, tests=False):
            if path.name == 'stamps.py' and path.parent.name == 'grasp_common':
                continue
            for number, line in enumerate(path.read_text().splitlines(), 1):
                if pattern.search(line):
                    offences.append(f'{path.relative_to(WORKSPACE)}:{number}: {line.strip()}')
    assert not offences, '\n'.join(offences)
