"""track_bag: the offline tracker over bags, as a user runs it (the installed command)."""

from __future__ import annotations

from pathlib import Path
import subprocess

import cv2
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PolygonStamped
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Image, JointState

from grasp_bags.reader import BagReader
from grasp_bags.records import BagError
from grasp_bags.writer import BagWriter
from grasp_testing.processes import installed_executable

WIDTH, HEIGHT = 200, 150
FRAMES = 12


def frame(index: int) -> np.ndarray:
    """A green disc moving right towards a fixed blue block; they touch at the end."""
    image = np.full((HEIGHT, WIDTH, 3), 40, np.uint8)
    cv2.rectangle(image, (140, 40), (180, 110), (40, 60, 220), -1)
    cx = 80 + 2.75 * index
    cv2.circle(image, (int(cx * 16), 75 * 16), 30 * 16, (40, 190, 70), -1, cv2.LINE_AA, shift=4)
    return image


def write_image_bag(path: Path, frames: int = FRAMES, topic: str = '/camera/image_raw') -> None:
    with BagWriter(path) as bag:
        for index in range(frames):
            message = Image(height=HEIGHT, width=WIDTH, encoding='rgb8', step=WIDTH * 3)
            message.header.stamp.sec = 100 + index
            message.header.frame_id = 'camera_optical_frame'
            message.data = frame(index).tobytes()
            bag.write(topic, 'sensor_msgs/msg/Image', (100 + index) * 10**9,
                      serialize_message(message))


def init_file(path: Path) -> Path:
    path.write_text(
        'objects:\n'
        '  disc: {polygon: [[80, 55], [60, 75], [80, 95], [100, 75]]}\n'
        '  block: {polygon: [[145, 45], [145, 105], [175, 105], [175, 45]]}\n'
    )
    return path


def track_bag(*args) -> subprocess.CompletedProcess:
    command = [str(installed_executable('grasp_vision_snakes', 'track_bag')), *map(str, args)]
    return subprocess.run(command, capture_output=True, text=True, timeout=120)


def read(path: Path, topic: str, msg_type):
    reader = BagReader(path)
    return [(raw.log_time_ns, deserialize_message(raw.data, msg_type))
            for raw in reader.messages([topic])]


def test_tracks_a_bag_and_writes_every_result_topic(tmp_path):
    bag, out = tmp_path / 'in', tmp_path / 'out'
    write_image_bag(bag)
    result = track_bag(bag, '--init', init_file(tmp_path / 'init.yaml'), '--output', out,
                       '--debug-image', '--quiet')
    assert result.returncode == 0, result.stderr
    assert f'{FRAMES} frames of /camera/image_raw' in result.stdout
    assert (out / 'metadata.yaml').is_file() and len(list(out.glob('*.mcap'))) == 1
    topics = {t.topic: (t.msgtype, t.count) for t in BagReader(out).topics}
    assert topics['/snakes/disc'] == ('geometry_msgs/msg/PolygonStamped', FRAMES)
    assert topics['/snakes/block'] == ('geometry_msgs/msg/PolygonStamped', FRAMES)
    assert topics['/snakes/status'] == ('diagnostic_msgs/msg/DiagnosticArray', FRAMES)
    assert topics['/snakes/debug_image'] == ('sensor_msgs/msg/Image', FRAMES)
    assert topics['/contacts'][1] == FRAMES
    snakes = read(out, '/snakes/disc', PolygonStamped)
    assert [m.header.stamp.sec for _, m in snakes] == list(range(100, 100 + FRAMES))
    assert [t for t, _ in snakes] == [(100 + i) * 10**9 for i in range(FRAMES)]
    last = np.array([(p.x, p.y) for p in snakes[-1][1].polygon.points])
    cx = 80 + 2.75 * (FRAMES - 1)
    assert np.abs(np.hypot(last[:, 0] - cx, last[:, 1] - 75) - 30).mean() < 1.0
    contacts = [m for _, m in read(out, '/contacts', JointState)]
    assert contacts[0].name == ['disc|block']
    distances = [m.position[0] for m in contacts]
    assert distances[0] == pytest.approx(30.0, abs=2.0)  # 140 − (80 + 30)
    assert distances[-1] < 1.0  # the disc reaches the block
    assert contacts[-1].velocity[0] <= 0.0
    statuses = [m for _, m in read(out, '/snakes/status', DiagnosticArray)]
    assert {s.hardware_id for s in statuses[-1].status} >= {'disc', 'block'}


def test_reads_a_bare_mcap_and_initialises_from_colour(tmp_path):
    bag = tmp_path / 'in'
    write_image_bag(bag, frames=4)
    bare = tmp_path / 'recording.mcap'
    next(bag.glob('*.mcap')).rename(bare)
    params = tmp_path / 'tracker.yaml'
    params.write_text('snake_tracker:\n  ros__parameters:\n    objects: [disc]\n'
                      '    disc: {color_range: [50, 100, 60, 80, 255, 255]}\n')
    out = tmp_path / 'out'
    result = track_bag(bare, '--params', params, '-o', out, '--quiet')
    assert result.returncode == 0, result.stderr
    snakes = read(out, '/snakes/disc', PolygonStamped)
    assert len(snakes) == 4
    points = np.array([(p.x, p.y) for p in snakes[-1][1].polygon.points])
    assert np.abs(np.hypot(points[:, 0] - (80 + 2.75 * 3), points[:, 1] - 75) - 30).mean() < 1.0


def test_bad_inputs_give_one_clear_error_and_no_output(tmp_path):
    out = tmp_path / 'out'
    missing = track_bag(tmp_path / 'nothing', '-o', out)
    assert missing.returncode == 2 and 'no such bag' in missing.stderr
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'not an mcap file at all' * 10)
    corrupt = track_bag(garbage, '-o', out, '--quiet')
    assert corrupt.returncode == 2 and 'track_bag:' in corrupt.stderr
    bag = tmp_path / 'in'
    write_image_bag(bag, frames=2)
    wrong_topic = track_bag(bag, '--image-topic', '/camera/other', '-o', out,
                            '--init', init_file(tmp_path / 'init.yaml'))
    assert wrong_topic.returncode == 2 and '/camera/image_raw' in wrong_topic.stderr
    bad_init = tmp_path / 'bad.yaml'
    bad_init.write_text('objects:\n  disc: {polygon: [[1, 1], [2, 2]]}\n')
    rejected = track_bag(bag, '--init', bad_init, '-o', out)
    assert rejected.returncode == 2 and 'disc' in rejected.stderr
    assert not out.exists()
    assert not list(tmp_path.glob('.out.partial-*'))


def write_chunked_mcap(path: Path, frames: int) -> None:
    """A bare MCAP file with one image per chunk, as a recorder that flushes often writes."""
    from mcap.writer import Writer

    with open(path, 'wb') as stream:
        writer = Writer(stream, chunk_size=1024)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema('sensor_msgs/msg/Image', 'ros2msg', b'')
        channel = writer.register_channel('/camera/image_raw', 'cdr', schema)
        for index in range(frames):
            message = Image(height=HEIGHT, width=WIDTH, encoding='rgb8', step=WIDTH * 3)
            message.header.stamp.sec = 100 + index
            message.data = frame(index).tobytes()
            t = (100 + index) * 10**9
            writer.add_message(channel, log_time=t, publish_time=t,
                               data=serialize_message(message))
        writer.finish()


def test_a_truncated_recording_keeps_what_came_before(tmp_path):
    recording = tmp_path / 'cut.mcap'
    write_chunked_mcap(recording, FRAMES)
    recording.write_bytes(recording.read_bytes()[: recording.stat().st_size * 2 // 3])
    out = tmp_path / 'out'
    result = track_bag(recording, '--init', init_file(tmp_path / 'init.yaml'), '-o', out,
                       '--quiet')
    assert result.returncode == 1, result.stderr
    assert 'ended early' in result.stderr
    written = read(out, '/snakes/disc', PolygonStamped)
    assert FRAMES // 3 < len(written) < FRAMES
    assert [m.header.stamp.sec for _, m in written] == list(range(100, 100 + len(written)))


def test_writer_leaves_nothing_behind_on_failure(tmp_path):
    target = tmp_path / 'result'
    with pytest.raises(RuntimeError), BagWriter(target) as bag:
        bag.write('/x', 'std_msgs/msg/String', 1, serialize_message(JointState()))
        raise RuntimeError('interrupted')
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(BagError, match='exists'):
        target.mkdir()
        BagWriter(target)
