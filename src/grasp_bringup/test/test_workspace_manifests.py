"""Every package of the workspace is a well-formed ament_python package.

colcon silently mis-detects a package whose manifest fails to parse, and a dependency that is
imported but not declared only shows on a user's fresh ROS install; these checks catch both.
"""

from __future__ import annotations

import ast
import configparser
from pathlib import Path
import re
import sys

from catkin_pkg.package import parse_package
import pytest

WORKSPACE = Path(__file__).resolve().parents[3]
PACKAGES = sorted(p.parent.name for p in (WORKSPACE / 'src').glob('*/package.xml'))

# Imported module -> the rosdep key that provides it. A module that is imported but in
# neither this table, the standard library nor the workspace fails the test: add it here
# with its key, and declare the key in package.xml.
ROSDEP_KEYS = {
    'rclpy': 'rclpy',
    'ament_index_python': 'ament_index_python',
    'domain_coordinator': 'domain_coordinator',
    'numpy': 'python3-numpy',
    'numba': 'python3-numba',
    'cv2': 'python3-opencv',
    'yaml': 'python3-yaml',
    'serial': 'python3-serial',
    'can': 'python3-can',
    'tqdm': 'python3-tqdm',
    'pytest': 'python3-pytest',
    'catkin_pkg': 'python3-catkin-pkg',
    'mcap': 'python3-mcap',
    'mcap_ros2': 'python3-mcap-ros2-support',
    'rosbags': 'python3-rosbags',
    'zstandard': 'python3-zstandard',
    'lz4': 'python3-lz4',
    'skimage': 'python3-skimage',
    'matplotlib': 'python3-matplotlib',
    'imageio_ffmpeg': 'python3-imageio-ffmpeg',
    'launch': 'launch',
    'launch_ros': 'launch_ros',
}
MESSAGE_PACKAGE = re.compile(r'.*_(msgs|srvs|interfaces)$')


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split('.')[0])
    return names


def _required_key(module: str, package: str) -> str | None:
    """The rosdep key that ``module`` needs, or None when it needs none."""
    if module in sys.stdlib_module_names or module == package or module == 'setuptools':
        return None
    if module in PACKAGES or MESSAGE_PACKAGE.match(module):
        return module
    if module in ROSDEP_KEYS:
        return ROSDEP_KEYS[module]
    raise AssertionError(f'{package} imports {module!r}: add its rosdep key to ROSDEP_KEYS')


def test_the_workspace_has_its_packages():
    expected = {'grasp_vision_snakes', 'grasp_supervisor', 'fma_gripper_driver',
                'fma_sim_camera', 'grasp_bringup', 'grasp_testing', 'grasp_runtime'}
    assert expected <= set(PACKAGES)


@pytest.mark.parametrize('package', PACKAGES)
def test_manifest_is_format_3_with_a_valid_maintainer(package):
    manifest = parse_package(WORKSPACE / 'src' / package / 'package.xml')
    assert manifest.package_format == 3
    assert manifest.name == package
    manifest.validate()  # raises on a bad maintainer e-mail, name or version
    assert manifest.maintainers and all('@' in m.email for m in manifest.maintainers)
    assert [e.content for e in manifest.exports if e.tagname == 'build_type'] == ['ament_python']


@pytest.mark.parametrize('package', PACKAGES)
def test_layout_follows_ament_python(package):
    root = WORKSPACE / 'src' / package
    assert (root / 'resource' / package).is_file()
    assert (root / package / '__init__.py').is_file()
    assert (root / 'test').is_dir()
    config = configparser.ConfigParser()
    config.read(root / 'setup.cfg')
    assert config['develop']['script_dir'] == f'$base/lib/{package}'
    assert config['install']['install_scripts'] == f'$base/lib/{package}'


@pytest.mark.parametrize('package', PACKAGES)
def test_every_import_is_a_declared_dependency(package):
    root = WORKSPACE / 'src' / package
    manifest = parse_package(root / 'package.xml')
    run_keys = {d.name for d in manifest.exec_depends + manifest.build_export_depends}
    test_keys = run_keys | {d.name for d in manifest.test_depends}
    missing = []
    for path in sorted(root.rglob('*.py')):
        if path.name == 'setup.py':
            continue
        is_test = 'test' in path.relative_to(root).parts[:1]
        declared = test_keys if is_test else run_keys
        for module in sorted(_imports(path)):
            key = _required_key(module, package)
            if key is not None and key not in declared:
                kind = 'test_depend' if is_test else 'exec_depend'
                missing.append(f'{path.relative_to(WORKSPACE)}: {module} -> <{kind}>{key}')
    assert not missing, 'undeclared dependencies:\n' + '\n'.join(missing)


@pytest.mark.parametrize('package', PACKAGES)
def test_installed_like_ros2_run_expects(package):
    """colcon installed the package marker, the manifest and every config file."""
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory(package))
    assert (share / 'package.xml').is_file()
    for config in (WORKSPACE / 'src' / package / 'config').glob('*'):
        assert (share / 'config' / config.name).is_file(), f'{config.name} not installed'
