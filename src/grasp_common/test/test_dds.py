"""The DDS environment: the profile chosen by GRASP_DDS_PROFILE, shared memory taken out."""

from __future__ import annotations

from pathlib import Path
import xml.etree.ElementTree as ET

import pytest

from grasp_common.dds import (
    PROFILES,
    apply_dds_defaults,
    installed_profile,
    profile_name,
    without_shared_memory,
)

NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>shm</transport_id><type>SHM</type><segment_size>16777216</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>udp</transport_id><type>UDPv4</type>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="p" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports><transport_id>shm</transport_id><transport_id>udp</transport_id></userTransports>
    </rtps>
  </participant>
</profiles>
"""


def _prefix(tmp_path: Path) -> Path:
    config = tmp_path / 'share' / 'grasp_bringup' / 'config'
    config.mkdir(parents=True)
    for name in PROFILES.values():
        (config / name).write_text(PROFILE)
    return tmp_path


def test_the_setting_chooses_the_profile_and_single_host_is_the_default(tmp_path):
    assert profile_name({}) == 'fastdds_shm.xml'
    assert profile_name({'GRASP_DDS_PROFILE': ''}) == 'fastdds_shm.xml'
    assert profile_name({'GRASP_DDS_PROFILE': 'multi_host'}) == 'fastdds_multihost.xml'
    with pytest.raises(ValueError, match="GRASP_DDS_PROFILE='multihost': choose one of "
                                         'single_host, multi_host'):
        profile_name({'GRASP_DDS_PROFILE': 'multihost'})
    prefix = _prefix(tmp_path)
    env = {'AMENT_PREFIX_PATH': str(prefix), 'GRASP_DDS_PROFILE': 'multi_host'}
    assert installed_profile(env) == prefix / 'share/grasp_bringup/config/fastdds_multihost.xml'
    apply_dds_defaults(env)
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'].endswith('fastdds_multihost.xml')
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    mine = {'AMENT_PREFIX_PATH': str(prefix), 'GRASP_DDS_PROFILE': 'multi_host',
            'FASTDDS_DEFAULT_PROFILES_FILE': '/my.xml'}
    apply_dds_defaults(mine)  # a file of the user's wins over the choice
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in mine


def test_without_shared_memory_keeps_everything_but_the_shm_transport():
    stripped = ET.fromstring(without_shared_memory(PROFILE))
    types = [t.text for t in stripped.iter(f'{NS}type')]
    assert types == ['UDPv4']
    used = [t.text for t in stripped.iter(f'{NS}userTransports') for t in t]
    assert used == ['udp']
    assert stripped.findtext(f'.//{NS}receiveBufferSize') == '4194304'
    assert stripped.findtext(f'.//{NS}useBuiltinTransports') == 'false'
    assert without_shared_memory(ET.tostring(stripped, encoding='unicode')).count('UDPv4') == 1


def test_without_shared_memory_refuses_a_profile_left_with_no_udp():
    only_shm = PROFILE.replace('<type>UDPv4</type>', '<type>TCPv4</type>')
    with pytest.raises(ValueError, match='no UDP transport'):
        without_shared_memory(only_shm)
