"""BagReader on every layout users bring, on fixtures written here with rosbags and mcap.

rosbag2 directories of metadata versions 4 to 9 (MCAP and sqlite3), split bags, missing
metadata.yaml, bare .mcap and .db3 files, zstd / lz4 / uncompressed chunks, files without a
summary section or cut off, legacy type names, topics without a leading slash; and the bad
inputs: garbage, a corrupt metadata.yaml, an MCAP that is not a ROS 2 bag.
"""

from __future__ import annotations

import copy
from pathlib import Path
import sqlite3

from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
import yaml

from grasp_bags.definitions import message_definition
from grasp_bags.qos import default_qos
from grasp_bags.reader import BagReader
from grasp_bags.records import BagError
from grasp_bags.writer import BagWriter

JOINTS = 'sensor_msgs/msg/JointState'
COUNT = 30
T0 = 1_700_000_000 * 10**9


def joint_state(index: int) -> bytes:
    message = JointState(name=['finger1_a'], effort=[1000.0 * index])
    message.header.stamp.sec = index
    return serialize_message(message)


def efforts(reader: BagReader, topic: str = '/fma/state') -> list[float]:
    return [deserialize_message(m.data, JointState).effort[0] for m in reader.messages([topic])]


def expected(count: int = COUNT) -> list[float]:
    return [1000.0 * i for i in range(count)]


# -- fixtures -------------------------------------------------------------------------------


def write_mcap(path: Path, *, count: int = COUNT, topic: str = '/fma/state',
               schema_name: str = JOINTS, compression=CompressionType.ZSTD,
               summary: bool = True, chunk_size: int = 256, extra=None) -> Path:
    """A ROS 2 MCAP file as rosbag2 writes one (``extra(writer)`` may add other channels)."""
    with open(path, 'wb') as stream:
        options = {} if summary else {
            'index_types': IndexType.NONE, 'repeat_channels': False, 'repeat_schemas': False,
            'use_statistics': False, 'use_summary_offsets': False}
        writer = McapWriter(stream, chunk_size=chunk_size, compression=compression, **options)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema(schema_name, 'ros2msg',
                                        message_definition(JOINTS)[1].encode())
        channel = writer.register_channel(topic, 'cdr', schema, {
            'offered_qos_profiles': yaml.safe_dump([_qos_v9('best_effort')])})
        hook = extra(writer) if extra else None
        for index in range(count):
            t = T0 + index * 10**8
            writer.add_message(channel, log_time=t, publish_time=t, data=joint_state(index))
            if hook:
                hook(index, t)
        writer.finish()
    return path


def _qos_v9(reliability: str = 'reliable', durability: str = 'volatile') -> dict:
    infinite = {'sec': 9223372036, 'nsec': 854775807}
    return {'history': 'keep_last', 'depth': 7, 'reliability': reliability,
            'durability': durability, 'deadline': infinite, 'lifespan': infinite,
            'liveliness': 'automatic', 'liveliness_lease_duration': infinite,
            'avoid_ros_namespace_conventions': False}


def write_bag(path: Path, storage: str, *, count: int = COUNT, topic: str = '/fma/state',
              msgtype: str = JOINTS) -> Path:
    """A version 9 rosbag2 directory: MCAP by BagWriter, sqlite3 by rosbags' Writer; a
    legacy type name or a topic without its slash is then put in as old recorders wrote it."""
    qos = [default_qos(JOINTS)._replace(reliability=QosReliability.BEST_EFFORT, depth=7)]
    if storage == 'mcap':
        with BagWriter(path, compression='zstd') as bag:
            bag.add_topic('/fma/state', JOINTS, qos)
            for index in range(count):
                bag.write('/fma/state', JOINTS, T0 + index * 10**8, joint_state(index))
    else:
        with RosbagsWriter(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
            connection = writer.add_connection('/fma/state', JOINTS,
                                               typestore=get_typestore(Stores.ROS2_JAZZY),
                                               offered_qos_profiles=qos)
            for index in range(count):
                writer.write(connection, T0 + index * 10**8, joint_state(index))
    if (topic, msgtype) != ('/fma/state', JOINTS):
        _rewrite_metadata(path, lambda info: info['topics_with_message_count'][0][
            'topic_metadata'].update(name=topic, type=msgtype))
        (data_file,) = [f for f in path.iterdir() if f.suffix in ('.mcap', '.db3')]
        if storage == 'mcap':
            write_mcap(data_file.with_suffix('.tmp'), count=count, topic=topic,
                       schema_name=msgtype).replace(data_file)
        else:
            database = sqlite3.connect(data_file)
            database.execute('UPDATE topics SET name = ?, type = ?', (topic, msgtype))
            database.execute('UPDATE message_definitions SET topic_type = ?', (msgtype,))
            database.commit()
            database.close()
    return path


def _rewrite_metadata(path: Path, change) -> None:
    document = yaml.safe_load((path / 'metadata.yaml').read_text())
    change(document['rosbag2_bagfile_information'])
    (path / 'metadata.yaml').write_text(yaml.safe_dump(document, sort_keys=False))


NUMBERS = {'keep_last': 1, 'keep_all': 2, 'reliable': 1, 'best_effort': 2,
           'transient_local': 1, 'volatile': 2, 'automatic': 1, 'manual_by_topic': 3}


def downgrade(info: dict, version: int) -> None:
    """metadata.yaml as rosbag2 wrote version ``version`` (rosbag2_storage/yaml.hpp):
    v4 offered_qos_profiles, v5 files, v6 custom_data, v7 type_description_hash,
    v8 ros_distro, v9 QoS profiles as a list with names instead of a YAML string."""
    info['version'] = version
    for entry in info['topics_with_message_count']:
        topic = entry['topic_metadata']
        if version < 9:  # a YAML string; policies as numbers; Humble's "infinite"
            profiles = copy.deepcopy(topic['offered_qos_profiles'])
            for profile in profiles:
                for key in ('history', 'reliability', 'durability', 'liveliness'):
                    profile[key] = NUMBERS[profile[key]]
                for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
                    profile[key] = {'sec': 2147483647, 'nsec': 4294967295}
            topic['offered_qos_profiles'] = yaml.safe_dump(profiles)
        if version < 7:
            topic.pop('type_description_hash', None)
    if version < 8:
        info.pop('ros_distro', None)
    if version < 6:
        info.pop('custom_data', None)
    if version < 5:
        info.pop('files', None)


def write_foxy_bag(path: Path) -> Path:
    """A Foxy-era bag: metadata version 4, a .db3 without the schema table of later
    rosbag2 (topics with offered_qos_profiles, messages with raw CDR)."""
    path.mkdir()
    database = sqlite3.connect(path / f'{path.name}_0.db3')
    database.executescript(
        'CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,'
        ' serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);'
        'CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,'
        ' timestamp INTEGER NOT NULL, data BLOB NOT NULL);')
    qos = [_qos_v9('best_effort')]
    info = {'version': 9, 'topics_with_message_count': [
        {'topic_metadata': {'offered_qos_profiles': qos}}]}
    downgrade(info, 4)
    qos_text = info['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles']
    database.execute('INSERT INTO topics VALUES (1, ?, ?, ?, ?)',
                     ('/fma/state', JOINTS, 'cdr', qos_text))
    for index in range(COUNT):
        database.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?, ?)',
                         (T0 + index * 10**8, joint_state(index)))
    database.commit()
    database.close()
    metadata = {'rosbag2_bagfile_information': {
        'version': 4, 'storage_identifier': 'sqlite3',
        'relative_file_paths': [f'{path.name}_0.db3'],
        'duration': {'nanoseconds': (COUNT - 1) * 10**8},
        'starting_time': {'nanoseconds_since_epoch': T0},
        'message_count': COUNT,
        'topics_with_message_count': [{'topic_metadata': {
            'name': '/fma/state', 'type': JOINTS, 'serialization_format': 'cdr',
            'offered_qos_profiles': qos_text}, 'message_count': COUNT}],
        'compression_format': '', 'compression_mode': ''}}
    (path / 'metadata.yaml').write_text(yaml.safe_dump(metadata))
    return path


def check(reader: BagReader, count: int = COUNT, best_effort: bool = True) -> None:
    assert [(t.topic, t.msgtype, t.count) for t in reader.topics] == \
        [('/fma/state', JOINTS, count)]
    assert efforts(reader) == expected(count)
    times = [m.log_time_ns for m in reader.messages(['/fma/state'])]
    assert times == [T0 + i * 10**8 for i in range(count)]
    if best_effort:
        (qos,) = reader.topics[0].offered_qos
        assert qos.reliability == QosReliability.BEST_EFFORT
        assert qos.durability == QosDurability.VOLATILE and qos.depth == 7


# -- rosbag2 directories ----------------------------------------------------------------------


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('version', [5, 6, 7, 8, 9])
def test_metadata_versions_5_to_9(tmp_path, storage, version):
    bag = write_bag(tmp_path / 'bag', storage)
    _rewrite_metadata(bag, lambda info: downgrade(info, version))
    text = (bag / 'metadata.yaml').read_text()
    assert f'version: {version}' in text and ('ros_distro' in text) == (version >= 8)
    reader = BagReader(bag)
    check(reader)
    assert reader.warnings == [] and reader.notes == []


def test_metadata_version_4_foxy_sqlite(tmp_path):
    reader = BagReader(write_foxy_bag(tmp_path / 'foxy'))
    check(reader)
    assert reader.warnings == [] and reader.notes == []


def test_split_bag_reads_every_file_in_order(tmp_path):
    bag = tmp_path / 'split'
    with BagWriter(bag, split_bytes=600, chunk_size=200) as writer:
        for index in range(COUNT):
            writer.write('/fma/state', JOINTS, T0 + index * 10**8, joint_state(index))
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    files = info['relative_file_paths']
    assert len(files) >= 11  # bag_10.mcap must come after bag_9.mcap
    assert [f['path'] for f in info['files']] == files
    assert sum(f['message_count'] for f in info['files']) == COUNT
    check(BagReader(bag), best_effort=False)
    (bag / 'metadata.yaml').unlink()  # and in natural order without it
    reader = BagReader(bag)
    check(reader, best_effort=False)
    assert 'no metadata.yaml' in reader.notes[0] and reader.warnings == []


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_directory_without_metadata(tmp_path, storage):
    bag = write_bag(tmp_path / 'bag', storage)
    (bag / 'metadata.yaml').unlink()
    reader = BagReader(bag)
    check(reader)
    assert reader.warnings == []


def test_bare_mcap_and_bare_db3(tmp_path):
    check(BagReader(write_mcap(tmp_path / 'bare.mcap')))
    bag = write_bag(tmp_path / 'bag', 'sqlite3')
    bare = next(bag.glob('*.db3')).rename(tmp_path / 'bare.db3')
    check(BagReader(bare))


@pytest.mark.parametrize('compression', [CompressionType.ZSTD, CompressionType.LZ4,
                                         CompressionType.NONE])
def test_chunk_compression(tmp_path, compression):
    check(BagReader(write_mcap(tmp_path / 'bare.mcap', compression=compression)))
    # The same file inside a rosbag2 directory goes through rosbags' reader.
    bag = write_bag(tmp_path / 'bag', 'mcap')
    (mcap_file,) = bag.glob('*.mcap')
    write_mcap(mcap_file.with_suffix('.tmp'), compression=compression).replace(mcap_file)
    reader = BagReader(bag)
    check(reader)
    assert reader.warnings == [] and reader.notes == []


@pytest.mark.parametrize('storage', [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
@pytest.mark.parametrize('mode', [CompressionMode.FILE, CompressionMode.MESSAGE])
def test_rosbag2_compression_modes(tmp_path, storage, mode):
    """``ros2 bag record --compression-mode file|message --compression-format zstd``."""
    bag = tmp_path / 'compressed'
    writer = RosbagsWriter(bag, version=9, storage_plugin=storage)
    writer.set_compression(mode, CompressionFormat.ZSTD)
    with writer:
        connection = writer.add_connection(
            '/fma/state', JOINTS, typestore=get_typestore(Stores.ROS2_JAZZY),
            offered_qos_profiles=[default_qos(JOINTS)._replace(
                reliability=QosReliability.BEST_EFFORT, depth=7)])
        for index in range(COUNT):
            writer.write(connection, T0 + index * 10**8, joint_state(index))
    if mode == CompressionMode.FILE:
        assert all(f.suffix == '.zstd' for f in bag.iterdir() if f.name != 'metadata.yaml')
    check(BagReader(bag))


def test_files_without_a_summary_section(tmp_path):
    bare = write_mcap(tmp_path / 'bare.mcap', summary=False)
    reader = BagReader(bare)
    check(reader)
    assert reader.warnings == []
    bag = write_bag(tmp_path / 'bag', 'mcap')
    (mcap_file,) = bag.glob('*.mcap')
    write_mcap(mcap_file.with_suffix('.tmp'), summary=False).replace(mcap_file)
    check(BagReader(bag))


@pytest.mark.parametrize('layout', ['bare', 'rosbag2'])
def test_a_file_cut_off_keeps_what_came_before(tmp_path, layout):
    if layout == 'bare':
        path = write_mcap(tmp_path / 'cut.mcap', chunk_size=128)
        data_file = path
    else:
        path = write_bag(tmp_path / 'bag', 'mcap')
        (data_file,) = path.glob('*.mcap')
        write_mcap(data_file.with_suffix('.tmp'), chunk_size=128).replace(data_file)
    data_file.write_bytes(data_file.read_bytes()[: data_file.stat().st_size // 3])
    reader = BagReader(path)
    read = efforts(reader)
    assert 3 < len(read) < COUNT
    assert read == expected(len(read))
    assert any('cut off' in w for w in reader.warnings)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_legacy_type_names_and_topics_without_a_slash(tmp_path, storage):
    bag = write_bag(tmp_path / 'bag', storage, topic='fma/state', msgtype='sensor_msgs/JointState')
    check(BagReader(bag))
    bare = write_mcap(tmp_path / 'legacy.mcap', topic='fma/state',
                      schema_name='sensor_msgs/JointState')
    check(BagReader(bare))


# -- bad input --------------------------------------------------------------------------------


def test_garbage_and_missing_inputs_raise_one_clear_error(tmp_path):
    with pytest.raises(BagError, match='no such bag'):
        BagReader(tmp_path / 'missing')
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'\x00not an mcap file' * 50)
    with pytest.raises(BagError, match='not an MCAP file'):
        BagReader(garbage)
    database = tmp_path / 'garbage.db3'
    database.write_bytes(b'SQLite format 3\x00' + b'\xff' * 200)
    with pytest.raises(BagError, match=r'garbage\.db3'):
        BagReader(database)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='not a rosbag2 directory'):
        BagReader(tmp_path / 'empty')
    text = tmp_path / 'notes.txt'
    text.write_text('hello')
    with pytest.raises(BagError, match='not a rosbag2 directory'):
        BagReader(text)


@pytest.mark.parametrize('metadata', ['{{{ not yaml', 'version: 9\n', None])
def test_unusable_metadata_falls_back_to_the_storage_files(tmp_path, metadata):
    bag = write_bag(tmp_path / 'bag', 'mcap')
    if metadata is None:  # from a newer rosbag2 than this reader knows
        _rewrite_metadata(bag, lambda info: info.update(version=99))
    else:
        (bag / 'metadata.yaml').write_text(metadata)
    reader = BagReader(bag)
    check(reader)
    assert 'without it' in reader.notes[0] and reader.warnings == []


def test_metadata_naming_a_missing_file_is_one_error(tmp_path):
    bag = write_bag(tmp_path / 'bag', 'mcap')
    next(bag.glob('*.mcap')).unlink()
    with pytest.raises(BagError, match='bag'):
        BagReader(bag)


def _json_and_protobuf_channels(writer):
    json_schema = writer.register_schema('Pose', 'jsonschema', b'{"type": "object"}')
    json_channel = writer.register_channel('/foxglove/pose', 'json', json_schema)
    proto_schema = writer.register_schema('foo.Bar', 'protobuf', b'\x0a\x03foo')
    proto_channel = writer.register_channel('/proto', 'protobuf', proto_schema)

    def hook(index: int, t: int) -> None:
        writer.add_message(json_channel, log_time=t, publish_time=t, data=b'{"x": 1}')
        if index % 2 == 0:
            writer.add_message(proto_channel, log_time=t, publish_time=t, data=b'\x08\x01')

    return hook


@pytest.mark.parametrize('summary', [True, False])
def test_channels_that_are_not_ros2_are_skipped_with_a_count(tmp_path, summary):
    mixed = write_mcap(tmp_path / 'mixed.mcap', summary=summary,
                       extra=_json_and_protobuf_channels)
    reader = BagReader(mixed)
    check(reader)
    assert reader.skipped == {'/foxglove/pose': COUNT, '/proto': COUNT // 2}
    assert any('/foxglove/pose' in n and 'json' in n and str(COUNT) in n for n in reader.notes)
    assert any('/proto' in n and 'protobuf' in n for n in reader.notes)
    assert len(list(reader.messages())) == COUNT


def test_an_mcap_without_any_ros2_channel_is_not_a_ros2_bag(tmp_path):
    path = tmp_path / 'foxglove.mcap'
    with open(path, 'wb') as stream:
        writer = McapWriter(stream)
        writer.start(profile='', library='test')
        schema = writer.register_schema('Pose', 'jsonschema', b'{}')
        channel = writer.register_channel('/pose', 'json', schema)
        for index in range(5):
            writer.add_message(channel, log_time=index, publish_time=index, data=b'{}')
        writer.finish()
    with pytest.raises(BagError, match=r'not a ROS 2 bag.*/pose'):
        BagReader(path)


@pytest.mark.parametrize('compression', [CompressionType.ZSTD, CompressionType.LZ4,
                                         CompressionType.NONE])
def test_a_cut_inside_a_chunk_keeps_the_complete_messages_before_the_cut(tmp_path, compression):
    """A recorder killed mid-write, a full disk, a copy cut short: the file ends inside its
    (here only) chunk. Its compressed frame decompresses from the front, so every message
    before the cut is still there (mcap's readers lose the whole chunk)."""
    count = 3000  # about 250 KB: several lz4 and zstd blocks in one 1 MB chunk
    path = write_mcap(tmp_path / 'one_chunk.mcap', count=count, chunk_size=1 << 20,
                      compression=compression, summary=False)
    path.write_bytes(path.read_bytes()[: path.stat().st_size * 7 // 10])
    reader = BagReader(path)
    read = efforts(reader)
    assert count // 4 < len(read) < count
    assert read == expected(len(read))
    assert [t.count for t in reader.topics] == [len(read)]
    assert any('cut off inside a chunk' in w for w in reader.warnings)


def test_a_damaged_chunk_part_way_ends_the_file_there_with_a_warning(tmp_path):
    path = write_mcap(tmp_path / 'damaged.mcap', count=COUNT, chunk_size=256,
                      compression=CompressionType.LZ4)
    with open(path, 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert len(chunks) >= 4
    damaged = bytearray(path.read_bytes())
    third = chunks[2]  # garble the compressed records of the third chunk, keep its length
    end = third.chunk_start_offset + third.chunk_length
    damaged[end - third.compressed_size:end] = b'\x00' * third.compressed_size
    path.write_bytes(bytes(damaged))
    reader = BagReader(path)
    read = efforts(reader)
    assert 0 < len(read) < COUNT and read == expected(len(read))  # the chunks before, in order
    assert any('does not read whole' in w for w in reader.warnings)


def test_a_cut_off_file_with_no_complete_chunk_has_no_messages(tmp_path):
    path = write_mcap(tmp_path / 'stub.mcap', chunk_size=1 << 20)
    path.write_bytes(path.read_bytes()[:200])
    reader = BagReader(path)
    assert reader.topics == [] and list(reader.messages([])) == []
    assert any('cut off' in w for w in reader.warnings)
