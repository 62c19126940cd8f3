"""The two Fast DDS profiles the workspace ships (docs/dds.md, docs/deployment.md)."""

from __future__ import annotations

from pathlib import Path
import xml.etree.ElementTree as ET

from ament_index_python.packages import get_package_share_directory
import pytest

from grasp_common.dds import PROFILES, without_shared_memory

NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
CONFIG = Path(get_package_share_directory('grasp_bringup')) / 'config'


def _transports(name: str) -> dict[str, ET.Element]:
    root = ET.parse(CONFIG / name).getroot()
    return {d.findtext(f'{NS}type'): d for d in root.iter(f'{NS}transport_descriptor')}


@pytest.mark.parametrize('name', sorted(PROFILES.values()))
def test_each_profile_is_installed_and_gives_frames_a_16_mb_shared_memory_segment(name):
    transports = _transports(name)
    assert set(transports) == {'SHM', 'UDPv4'}
    assert transports['SHM'].findtext(f'{NS}segment_size') == str(16 * 1024 * 1024)
    root = ET.parse(CONFIG / name).getroot()
    assert root.findtext(f'.//{NS}useBuiltinTransports') == 'false'
    used = [t.text for t in root.iter(f'{NS}userTransports') for t in t]
    assert sorted(used) == sorted(d.findtext(f'{NS}transport_id') for d in transports.values())


def test_single_host_keeps_udp_on_loopback():
    udp = _transports(PROFILES['single_host'])['UDPv4']
    assert [a.text for a in udp.iter(f'{NS}address')] == ['127.0.0.1']


def test_multi_host_sends_udp_on_every_interface_with_buffers_for_frames():
    udp = _transports(PROFILES['multi_host'])['UDPv4']
    assert udp.find(f'{NS}interfaceWhiteList') is None
    assert int(udp.findtext(f'{NS}sendBufferSize')) >= 4 * 1024 * 1024
    assert int(udp.findtext(f'{NS}receiveBufferSize')) >= 4 * 1024 * 1024  # 4 raw frames
    assert int(udp.findtext(f'{NS}maxInitialPeersRange')) >= 8


def test_the_test_bed_profile_is_the_multi_host_one_without_shared_memory():
    text = (CONFIG / PROFILES['multi_host']).read_text()
    stripped = ET.fromstring(without_shared_memory(text))
    assert [t.text for t in stripped.iter(f'{NS}type')] == ['UDPv4']
    original = _transports(PROFILES['multi_host'])['UDPv4']
    udp = next(stripped.iter(f'{NS}transport_descriptor'))
    assert ET.tostring(udp) == ET.tostring(original)
