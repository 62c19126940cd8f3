"""BagWriter: bags that other tools decode, message definitions, crash-safe recordings."""

from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Point32, PolygonStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64
import yaml

from grasp_bags import definitions
from grasp_bags.definitions import message_definition, type_hash
from grasp_bags.qos import default_qos
from grasp_bags.reader import BagReader
from grasp_bags.writer import BagWriter

T0 = 1_700_000_000 * 10**9


def sample_messages() -> list[tuple[str, str, object]]:
    image = Image(height=3, width=4, encoding='rgb8', step=12, data=bytes(range(36)))
    image.header.frame_id = 'camera_optical_frame'
    polygon = PolygonStamped()
    polygon.polygon.points = [Point32(x=1.0, y=2.0), Point32(x=3.0, y=4.0), Point32(x=0.0, y=5.0)]
    status = DiagnosticArray(status=[DiagnosticStatus(name='finger1', level=DiagnosticStatus.OK)])
    return [
        ('/camera/image_raw', 'sensor_msgs/msg/Image', image),
        ('/camera/camera_info', 'sensor_msgs/msg/CameraInfo',
         CameraInfo(width=4, height=3, distortion_model='plumb_bob', d=[0.0] * 5)),
        ('/snakes/finger1', 'geometry_msgs/msg/PolygonStamped', polygon),
        ('/snakes/status', 'diagnostic_msgs/msg/DiagnosticArray', status),
        ('/fma/state', 'sensor_msgs/msg/JointState',
         JointState(name=['finger1_a'], position=[0.0], velocity=[0.0], effort=[5e4])),
        ('/arm/z_command', 'std_msgs/msg/Float64', Float64(data=0.02)),
    ]


def write_sample(path: Path, frames: int = 3, **options) -> None:
    with BagWriter(path, **options) as bag:
        bag.add_topic('/supervisor/phase', 'std_msgs/msg/String', [default_qos('x')._replace(
            durability=QosDurability.TRANSIENT_LOCAL, depth=1)])
        for index in range(frames):
            for topic, msgtype, message in sample_messages():
                bag.write(topic, msgtype, T0 + index * 10**8, serialize_message(message))


def test_metadata_is_version_9_with_qos_hashes_and_files(tmp_path):
    bag = tmp_path / 'bag'
    write_sample(bag)
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['bag_0.mcap'] and info['ros_distro'] == 'jazzy'
    assert info['message_count'] == 18
    assert info['starting_time']['nanoseconds_since_epoch'] == T0
    assert info['duration']['nanoseconds'] == 2 * 10**8
    assert info['files'] == [{'path': 'bag_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': T0},
                              'duration': {'nanoseconds': 2 * 10**8}, 'message_count': 18}]
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    image = topics['/camera/image_raw']
    assert image['message_count'] == 3
    assert image['topic_metadata']['serialization_format'] == 'cdr'
    (qos,) = image['topic_metadata']['offered_qos_profiles']
    assert (qos['reliability'], qos['durability'], qos['depth']) == ('reliable', 'volatile', 5)
    assert topics['/fma/state']['topic_metadata']['offered_qos_profiles'][0]['depth'] == 10
    phase = topics['/supervisor/phase']
    assert phase['message_count'] == 0
    assert phase['topic_metadata']['offered_qos_profiles'][0]['durability'] == 'transient_local'
    prefixes = [sys.prefix, *os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)]
    (description_file, *_) = [Path(p) / 'share/sensor_msgs/msg/Image.json' for p in prefixes
                              if (Path(p) / 'share/sensor_msgs/msg/Image.json').is_file()]
    description = json.loads(description_file.read_text())
    assert image['topic_metadata']['type_description_hash'] == \
        description['type_hashes'][0]['hash_string']


def test_foxglove_style_decoding_with_the_stored_schemas(tmp_path):
    """mcap_ros2 decodes CDR from the ros2msg schema text alone, as Foxglove does."""
    bag = tmp_path / 'bag'
    write_sample(bag)
    decoded: dict[str, object] = {}
    with open(bag / 'bag_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 18
        assert all(s.encoding == 'ros2msg' for s in summary.schemas.values())
        assert all(c.message_encoding == 'cdr' for c in summary.channels.values())
        for _, channel, _, message in reader.iter_decoded_messages():
            decoded[channel.topic] = message
    assert bytes(decoded['/camera/image_raw'].data) == bytes(range(36))
    assert decoded['/camera/image_raw'].header.frame_id == 'camera_optical_frame'
    assert [(p.x, p.y) for p in decoded['/snakes/finger1'].polygon.points] == \
        [(1.0, 2.0), (3.0, 4.0), (0.0, 5.0)]
    assert decoded['/snakes/status'].status[0].name == 'finger1'
    assert list(decoded['/fma/state'].effort) == [5e4]
    assert decoded['/arm/z_command'].data == 0.02
    assert decoded['/camera/camera_info'].distortion_model == 'plumb_bob'


def test_rosbags_reads_it_as_a_rosbag2_directory(tmp_path):
    """rosbags checks metadata.yaml against the MCAP channels (topic, type, QoS) and
    deserialises with types built from the stored definitions, as ``ros2 bag`` would."""
    bag = tmp_path / 'bag'
    write_sample(bag)
    with RosbagsReader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert len(list(reader.messages())) == 18
    assert counts['/camera/image_raw'] == 3 and counts['/supervisor/phase'] == 0
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        wanted = [c for c in reader.connections
                  if c.topic in ('/camera/image_raw', '/snakes/finger1', '/arm/z_command')]
        seen = {}
        for connection, _, data in reader.messages(connections=wanted):
            seen[connection.topic] = reader.deserialize(data, connection.msgtype)
    assert seen['/camera/image_raw'].width == 4
    assert bytes(seen['/camera/image_raw'].data) == bytes(range(36))
    assert seen['/snakes/finger1'].polygon.points[2].y == 5.0
    assert seen['/arm/z_command'].data == 0.02


def test_message_definitions_are_the_installed_msg_files():
    encoding, text = message_definition('sensor_msgs/msg/Image')
    assert encoding == 'ros2msg'
    assert text.startswith('# This message contains an uncompressed image')
    assert text.count('MSG: std_msgs/Header\n') == 1
    assert text.count('MSG: builtin_interfaces/Time\n') == 1
    assert '=' * 80 + '\nMSG: std_msgs/Header\n' in text
    assert message_definition('sensor_msgs/Image') == (encoding, text)  # legacy name
    assert type_hash('sensor_msgs/msg/Image').startswith('RIHS01_')
    assert message_definition('no_such_msgs/msg/Thing') == ('', '')
    assert type_hash('no_such_msgs/msg/Thing') == ''


def test_message_definitions_of_a_package_of_ones_own(tmp_path, monkeypatch):
    """A workspace interface package: its .msg files found through AMENT_PREFIX_PATH,
    relative field types resolved in its own package, each dependency once."""
    share = tmp_path / 'prefix' / 'share' / 'grip_msgs' / 'msg'
    share.mkdir(parents=True)
    (share / 'Grip.msg').write_text('# a grip\nstd_msgs/Header header\nFinger[] fingers\n'
                                    'Finger thumb\nuint8 MODE=1\n')
    (share / 'Finger.msg').write_text('string name  # chamber\nfloat64[3] pressures\n'
                                      'builtin_interfaces/Time stamp\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{tmp_path / "prefix"}{os.pathsep}'
                       + os.environ.get('AMENT_PREFIX_PATH', ''))
    definitions.message_definition.cache_clear()
    try:
        encoding, text = message_definition('grip_msgs/msg/Grip')
    finally:
        definitions.message_definition.cache_clear()
    assert encoding == 'ros2msg'
    sections = text.split('=' * 80 + '\n')
    assert sections[0].startswith('# a grip\n')
    assert [s.splitlines()[0] for s in sections[1:]] == [
        'MSG: grip_msgs/Finger', 'MSG: builtin_interfaces/Time', 'MSG: std_msgs/Header']
    assert text.count('MSG: builtin_interfaces/Time') == 1


@pytest.mark.parametrize('compression', ['none', 'zstd', 'lz4'])
def test_every_chunk_compression_reads_back(tmp_path, compression):
    bag = tmp_path / 'bag'
    write_sample(bag, frames=5, compression=compression, chunk_size=2000)
    with open(bag / 'bag_0.mcap', 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert len(chunks) > 1
    assert {c.compression for c in chunks} == {'' if compression == 'none' else compression}
    reader = BagReader(bag)
    images = [deserialize_message(m.data, Image) for m in reader.messages(['/camera/image_raw'])]
    assert len(images) == 5 and bytes(images[-1].data) == bytes(range(36))
    with RosbagsReader(bag) as rosbags_reader:
        assert len(list(rosbags_reader.messages())) == 30


def test_a_recording_keeps_what_was_flushed_when_killed(tmp_path):
    """What a SIGKILL leaves: the files as they are on disk, no metadata.yaml."""
    target = tmp_path / 'recording'
    writer = BagWriter(target, atomic=False, chunk_size=1 << 20).open()
    for index in range(20):
        writer.write('/fma/state', 'sensor_msgs/msg/JointState', T0 + index,
                     serialize_message(JointState(name=['a'], effort=[float(index)])))
    writer.flush()
    for index in range(20, 25):  # in the chunk being built: lost with the process
        writer.write('/fma/state', 'sensor_msgs/msg/JointState', T0 + index,
                     serialize_message(JointState(name=['a'], effort=[float(index)])))
    left = tmp_path / 'left'
    shutil.copytree(target, left)  # the directory as a killed process leaves it
    writer.close()
    assert not (left / 'metadata.yaml').exists()
    reader = BagReader(left)
    efforts = [deserialize_message(m.data, JointState).effort[0] for m in reader.messages()]
    assert efforts == [float(i) for i in range(20)]
    assert 'no metadata.yaml' in reader.notes[0]
    closed = BagReader(target)
    assert [t.count for t in closed.topics] == [25] and closed.warnings == []


def test_a_recording_is_closed_properly_even_on_an_exception(tmp_path):
    target = tmp_path / 'recording'
    with pytest.raises(RuntimeError), BagWriter(target, atomic=False) as bag:
        bag.write('/fma/state', 'sensor_msgs/msg/JointState', T0,
                  serialize_message(JointState(name=['a'], effort=[1.0])))
        raise RuntimeError('the recorder failed')
    info = yaml.safe_load((target / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['message_count'] == 1
    assert BagReader(target).topics[0].offered_qos[0].reliability == QosReliability.RELIABLE
