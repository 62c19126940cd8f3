"""tools/env.sh gives a shell what a sourced ROS 2 install gives it."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess

import pytest

WORKSPACE = Path(__file__).resolve().parents[3]
VENV_INDEX = WORKSPACE / '.venv' / 'share' / 'ament_index' / 'resource_index'

# What `ros2 interface show std_srvs/srv/Trigger` looks up: the package's rosidl_interfaces
# resource in the ament index, then the .srv file under its share directory.
FIND_TRIGGER = """
from ament_index_python.packages import get_package_share_directory, get_resource
content, prefix = get_resource('rosidl_interfaces', 'std_srvs')
assert 'srv/Trigger.srv' in content.split(), content
print(get_package_share_directory('std_srvs') + '/srv/Trigger.srv')
"""


def _sourced(command: str, extra_env: dict[str, str] | None = None) -> str:
    """Run ``command`` in a clean bash that sourced tools/env.sh; its stdout."""
    env = {'PATH': '/usr/bin:/bin', 'HOME': os.environ.get('HOME', '/tmp')}
    env.update(extra_env or {})
    result = subprocess.run(
        ['bash', '-c', f'source tools/env.sh && {command}'], cwd=WORKSPACE, env=env,
        capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 0, result.stderr
    return result.stdout


@pytest.mark.skipif(not (VENV_INDEX / 'packages' / 'std_srvs').exists(),
                    reason='the ROS interfaces come from a ROS install, not the venv')
def test_the_interfaces_of_the_ros_wheels_are_found_through_the_ament_index():
    path = Path(_sourced(f'python -c "{FIND_TRIGGER}"').strip())
    assert path.is_file() and 'Trigger' in path.name


def test_sourcing_twice_puts_each_prefix_on_the_path_once():
    prefixes = _sourced('source tools/env.sh && echo "$AMENT_PREFIX_PATH"').strip().split(':')
    assert len(prefixes) == len(set(prefixes)), prefixes


def test_the_dds_defaults_stay_on_this_machine_and_what_the_user_set_wins():
    assert _sourced('echo "$ROS_AUTOMATIC_DISCOVERY_RANGE"').strip() == 'LOCALHOST'
    chosen = _sourced('echo "$ROS_AUTOMATIC_DISCOVERY_RANGE"',
                      {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}).strip()
    assert chosen == 'SUBNET'


def test_grasp_dds_profile_chooses_the_profile_file():
    single = _sourced('echo "$FASTRTPS_DEFAULT_PROFILES_FILE"').strip()
    assert single.endswith('src/grasp_bringup/config/fastdds_shm.xml')
    multi = _sourced('echo "$FASTRTPS_DEFAULT_PROFILES_FILE $FASTDDS_DEFAULT_PROFILES_FILE"',
                     {'GRASP_DDS_PROFILE': 'multi_host'}).split()
    assert multi[0] == multi[1] and multi[0].endswith('config/fastdds_multihost.xml')
    assert Path(multi[0]).is_file()
    assert _sourced('echo "$FASTRTPS_DEFAULT_PROFILES_FILE"',
                    {'GRASP_DDS_PROFILE': 'multi_host',
                     'FASTRTPS_DEFAULT_PROFILES_FILE': '/mine.xml'}).strip() == '/mine.xml'
