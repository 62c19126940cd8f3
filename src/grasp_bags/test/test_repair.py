"""repair_bag (``bag_record --repair``) on what killed recorders and cut-off copies leave.

The recordings are made with BagWriter as bag_record makes them and "killed" by copying the
directory while the writer is still open (what SIGKILL leaves on disk); cut-off files are
truncated by hand. A repaired bag must say what a cleanly closed one says, and be read by
BagReader and by rosbags' rosbag2 reader (as ros2 bag would) without notes or warnings.
"""

from __future__ import annotations

from pathlib import Path
import shutil

from mcap.reader import make_reader
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader as RosbagsReader
from sensor_msgs.msg import JointState
from std_msgs.msg import String
import yaml

from grasp_bags.mcap_scan import McapScan
from grasp_bags.qos import default_qos
from grasp_bags.reader import BagReader
from grasp_bags.repair import RepairError, repair_bag
from grasp_bags.writer import BagWriter

T0 = 1_700_000_000 * 10**9
STATE, PHASE = 'sensor_msgs/msg/JointState', 'std_msgs/msg/String'
BEST_EFFORT = default_qos(STATE)._replace(reliability=QosReliability.BEST_EFFORT, depth=5)
LATCHED = default_qos(PHASE)._replace(durability=QosDurability.TRANSIENT_LOCAL, depth=1)


def state(index: int, size: int = 1) -> bytes:
    """A JointState of ``size`` joints; its noise keeps compression from shrinking it away."""
    noise = np.random.default_rng(index).random(size)
    return serialize_message(JointState(name=[f'j{i}' for i in range(size)],
                                        effort=[float(index), *noise[1:]]))


def index_of(data: bytes) -> int:
    return int(deserialize_message(data, JointState).effort[0])


def killed_recording(tmp_path: Path, count: int, *, compression: str = 'lz4',
                     chunk_size: int = 1 << 20, size: int = 1, split_bytes: int = 0) -> Path:
    """What bag_record leaves when killed after ``count`` flushed messages."""
    target = tmp_path / 'recording'
    writer = BagWriter(target, atomic=False, compression=compression, chunk_size=chunk_size,
                       split_bytes=split_bytes).open()
    writer.add_topic('/fma/state', STATE, [BEST_EFFORT])
    writer.add_topic('/supervisor/phase', PHASE, [LATCHED])
    writer.write('/supervisor/phase', PHASE, T0, serialize_message(String(data='touch')))
    for index in range(count):
        writer.write('/fma/state', STATE, T0 + index * 10**7, state(index, size))
    writer.flush()
    left = tmp_path / 'killed'
    shutil.copytree(target, left)
    writer.close()
    assert not (left / 'metadata.yaml').exists()
    return left


def summary_of(file: Path):
    with open(file, 'rb') as stream:
        return make_reader(stream).get_summary()


def info(bag: Path) -> dict:
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def test_a_killed_recording_gets_its_metadata_and_complete_files(tmp_path):
    bag = killed_recording(tmp_path, 50)
    (storage,) = bag.glob('*.mcap')
    scan = McapScan(storage)
    assert len(list(scan.messages())) == 51 and not scan.end.complete and not scan.end.cut
    lines: list[str] = []
    result = repair_bag(bag, say=lines.append)
    assert result.changed and result.messages == 51
    assert 'no summary section' in lines[0] and 'lz4 chunks as before' in lines[0]
    assert lines[-1].startswith('metadata.yaml: written: 51 messages')
    # the file: complete, lz4 as recorded, every message kept with its times
    summary = summary_of(storage)
    assert summary.statistics.message_count == 51
    assert {c.compression for c in summary.chunk_indexes} == {'lz4'}
    assert not list(bag.glob('*.orig'))  # nothing was lost: no original to keep
    # metadata.yaml: what BagWriter.close would have written
    meta = info(bag)
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['message_count'] == 51
    assert meta['starting_time']['nanoseconds_since_epoch'] == T0
    assert meta['duration']['nanoseconds'] == 49 * 10**7
    assert meta['relative_file_paths'] == [storage.name]
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert {n: (t['topic_metadata']['type'], t['message_count']) for n, t in topics.items()} \
        == {'/fma/state': (STATE, 50), '/supervisor/phase': (PHASE, 1)}
    (offered,) = topics['/fma/state']['topic_metadata']['offered_qos_profiles']
    assert (offered['reliability'], offered['depth']) == ('best_effort', 5)
    (offered,) = topics['/supervisor/phase']['topic_metadata']['offered_qos_profiles']
    assert offered['durability'] == 'transient_local'
    assert topics['/fma/state']['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    # readers: ours without a note, and rosbags' rosbag2 directory reader (as ros2 bag)
    reader = BagReader(bag)
    assert reader.notes == [] and reader.warnings == []
    assert [index_of(m.data) for m in reader.messages(['/fma/state'])] == list(range(50))
    with RosbagsReader(bag) as rosbags:
        assert rosbags.message_count == 51
        assert {c.topic: c.msgcount for c in rosbags.connections} == {
            '/fma/state': 50, '/supervisor/phase': 1}


@pytest.mark.parametrize('compression', ['lz4', 'zstd', 'none'])
def test_a_file_cut_off_inside_a_chunk_keeps_every_complete_message(tmp_path, compression):
    # one large chunk of 2 KB messages: a cut at 60 % ends inside it
    bag = killed_recording(tmp_path, 200, compression=compression, chunk_size=8 << 20,
                           size=120)
    (storage,) = bag.glob('*.mcap')
    original = storage.read_bytes()
    storage.write_bytes(original[: len(original) * 6 // 10])
    before = BagReader(bag)
    readable = [index_of(m.data) for m in before.messages(['/fma/state'])]
    assert any('cut off inside a chunk' in w for w in before.warnings)
    assert 60 < len(readable) < 200 and readable == list(range(len(readable)))

    lines: list[str] = []
    result = repair_bag(bag, say=lines.append)
    (outcome,) = result.files
    assert outcome.rewritten and outcome.messages == len(readable) + 1
    assert outcome.salvaged == len(readable) + 1  # all of them were in the cut chunk
    assert outcome.kept_original == storage.name + '.orig'
    assert (bag / outcome.kept_original).read_bytes() == original[: len(original) * 6 // 10]
    assert 'the original is kept' in lines[0]
    after = BagReader(bag)
    assert after.warnings == [] and after.notes == []
    assert [index_of(m.data) for m in after.messages(['/fma/state'])] == readable
    summary = summary_of(storage)
    assert {c.compression for c in summary.chunk_indexes} == \
        {'' if compression == 'none' else compression}
    assert info(bag)['message_count'] == len(readable) + 1


def test_a_split_recording_rewrites_only_the_file_that_was_not_closed(tmp_path):
    bag = killed_recording(tmp_path, 300, chunk_size=4096, size=20, split_bytes=20_000)
    files = sorted(bag.glob('*.mcap'), key=lambda f: int(f.stem.rsplit('_', 1)[1]))
    assert len(files) >= 3
    closed = {f: f.stat().st_mtime_ns for f in files[:-1]}
    result = repair_bag(bag)
    assert [f.rewritten for f in result.files] == [False] * (len(files) - 1) + [True]
    assert {f: f.stat().st_mtime_ns for f in files[:-1]} == closed  # left as they were
    meta = info(bag)
    assert meta['relative_file_paths'] == [f.name for f in files]
    assert sum(f['message_count'] for f in meta['files']) == meta['message_count'] == 301
    reader = BagReader(bag)
    assert [index_of(m.data) for m in reader.messages(['/fma/state'])] == list(range(300))


def test_a_complete_bag_is_left_as_it_is(tmp_path):
    bag = tmp_path / 'closed'
    with BagWriter(bag) as writer:
        writer.write('/fma/state', STATE, T0, state(0))
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    lines: list[str] = []
    result = repair_bag(bag, say=lines.append)
    assert not result.changed
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before
    assert 'left as it is' in lines[-1]


def test_a_cut_off_copy_of_a_closed_bag_gets_new_metadata_and_keeps_the_old(tmp_path):
    bag = tmp_path / 'closed'
    with BagWriter(bag, chunk_size=4096) as writer:
        for index in range(100):
            writer.write('/fma/state', STATE, T0 + index, state(index, 20))
    (storage,) = bag.glob('*.mcap')
    storage.write_bytes(storage.read_bytes()[: storage.stat().st_size // 2])
    old = (bag / 'metadata.yaml').read_text()
    result = repair_bag(bag)
    assert result.metadata_kept == 'metadata.yaml.orig'
    assert (bag / 'metadata.yaml.orig').read_text() == old
    kept = info(bag)['message_count']
    assert 0 < kept < 100 == yaml.safe_load(old)['rosbag2_bagfile_information']['message_count']
    assert len(list(BagReader(bag).messages())) == kept


def test_a_bare_mcap_file_is_completed_in_place(tmp_path):
    bag = killed_recording(tmp_path, 10)
    (storage,) = bag.glob('*.mcap')
    bare = shutil.copy(storage, tmp_path / 'bare.mcap')
    result = repair_bag(bare)
    assert result.files[0].rewritten and summary_of(Path(bare)).statistics.message_count == 11
    assert not (tmp_path / 'metadata.yaml').exists()


def test_what_cannot_be_repaired_is_refused_and_left_alone(tmp_path):
    with pytest.raises(RepairError, match='no such bag'):
        repair_bag(tmp_path / 'missing')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(RepairError, match=r'no \.mcap files'):
        repair_bag(tmp_path / 'empty')
    garbage = tmp_path / 'garbage'
    garbage.mkdir()
    (garbage / 'garbage_0.mcap').write_bytes(b'not a bag' * 10)
    with pytest.raises(RepairError, match='not an MCAP file'):
        repair_bag(garbage)
    assert (garbage / 'garbage_0.mcap').read_bytes() == b'not a bag' * 10
    nothing = tmp_path / 'nothing'
    nothing.mkdir()
    (nothing / 'nothing_0.mcap').write_bytes(b'')  # killed before its first flush
    with pytest.raises(RepairError, match='no messages'):
        repair_bag(nothing)
    assert sorted(p.name for p in nothing.iterdir()) == ['nothing_0.mcap']
    sqlite = tmp_path / 'sqlite'
    sqlite.mkdir()
    (sqlite / 'sqlite_0.db3').write_bytes(b'')
    with pytest.raises(RepairError, match='only MCAP storage'):
        repair_bag(sqlite)
