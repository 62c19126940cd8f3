"""bag_play and bag_record as users run them (the installed commands), with track_bag.

Round trip record → play → track; play's options (topics, remap, rate, start offset,
restamp, loop, recorded QoS); record's QoS adaptation, topics that never appear,
SIGINT, SIGTERM and SIGKILL; bad bags.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path
import signal
import subprocess
import time

import cv2
from geometry_msgs.msg import PolygonStamped
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter
import numpy as np
import pytest
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.interfaces import QosDurability, QosReliability
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64, String
import yaml

from grasp_bags.definitions import message_definition
from grasp_bags.qos import default_qos
from grasp_bags.reader import BagReader
from grasp_bags.writer import BagWriter
from grasp_testing.processes import installed_executable

pytestmark = pytest.mark.integration

WIDTH, HEIGHT, FRAMES = 200, 150, 10
T0 = 1_700_000_000 * 10**9
STEP = 10**8  # 10 Hz
RELIABLE_10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def scene(index: int) -> np.ndarray:
    image = np.full((HEIGHT, WIDTH, 3), 40, np.uint8)
    cv2.rectangle(image, (140, 40), (180, 110), (40, 60, 220), -1)
    cx = 80 + 2.75 * index
    cv2.circle(image, (int(cx * 16), 75 * 16), 30 * 16, (40, 190, 70), -1, cv2.LINE_AA, shift=4)
    return image


def stamped(message, index: int):
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(T0 + index * STEP, 10**9)
    message.header.frame_id = 'camera_optical_frame'
    return message


def write_camera_bag(path: Path, frames: int = FRAMES, qos=None) -> Path:
    """What the camera node and the driver publish: images, camera info, chamber pressures,
    and a Z command (no header); ``qos`` = {topic: offered profiles} as recorded."""
    with BagWriter(path) as bag:
        for topic, offered in (qos or {}).items():
            msgtype = {'/fma/state': 'sensor_msgs/msg/JointState',
                       '/supervisor/phase': 'std_msgs/msg/String'}[topic]
            bag.add_topic(topic, msgtype, offered)
        for index in range(frames):
            t = T0 + index * STEP
            pixels = scene(index)
            image = stamped(Image(height=HEIGHT, width=WIDTH, encoding='rgb8', step=WIDTH * 3,
                                  data=pixels.tobytes()), index)
            bag.write('/camera/image_raw', 'sensor_msgs/msg/Image', t, serialize_message(image))
            bag.write('/camera/camera_info', 'sensor_msgs/msg/CameraInfo', t,
                      serialize_message(stamped(CameraInfo(width=WIDTH, height=HEIGHT), index)))
            state = stamped(JointState(name=['finger1_a'], effort=[1000.0 * index]), index)
            bag.write('/fma/state', 'sensor_msgs/msg/JointState', t, serialize_message(state))
            bag.write('/arm/z_command', 'std_msgs/msg/Float64', t,
                      serialize_message(Float64(data=0.001 * index)))
        if qos and '/supervisor/phase' in qos:
            bag.write('/supervisor/phase', 'std_msgs/msg/String', T0,
                      serialize_message(String(data='grasp')))
    return path


def wait_exit(process, timeout: float = 30.0) -> int:
    try:
        return process.process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        raise AssertionError(f'{process.command[0]} still running after {timeout} s:\n'
                             f'{process.output()[-3000:]}') from None


def run(package: str, executable: str, *args, timeout: float = 60.0):
    command = [str(installed_executable(package, executable)), *map(str, args)]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


def chunk_compressions(bag: Path) -> set[str]:
    """The chunk compressions of a bag's MCAP file, from its summary section."""
    (storage,) = bag.glob('*.mcap')
    with open(storage, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.chunk_indexes
    return {chunk.compression for chunk in summary.chunk_indexes}


def metadata(path: Path) -> dict:
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}


# -- round trip -----------------------------------------------------------------------------


def test_round_trip_record_play_track(node_processes, tmp_path):
    source = write_camera_bag(tmp_path / 'source')
    recording = tmp_path / 'recording'
    topics = ['/camera/image_raw', '/camera/camera_info', '/fma/state']
    recorder = node_processes.start('grasp_bags', 'bag_record', *topics, '-o', recording,
                                    '--max-messages', 3 * FRAMES)
    player = node_processes.start('grasp_bags', 'bag_play', source, '--topics', *topics,
                                  '--wait-for-subscribers', 1)
    assert wait_exit(player) == 0, player.output()
    assert f'published {3 * FRAMES} messages' in player.output()
    assert wait_exit(recorder) == 0, recorder.output()
    assert f'wrote {recording}: {3 * FRAMES} messages' in recorder.output()

    topics_meta = metadata(recording)
    assert {n: t['message_count'] for n, t in topics_meta.items()} == dict.fromkeys(topics, FRAMES)
    (image_qos,) = topics_meta['/camera/image_raw']['topic_metadata']['offered_qos_profiles']
    assert (image_qos['reliability'], image_qos['durability']) == ('reliable', 'volatile')
    reader = BagReader(recording)
    images = [deserialize_message(m.data, Image) for m in reader.messages(['/camera/image_raw'])]
    assert [i.header.stamp.sec * 10**9 + i.header.stamp.nanosec for i in images] == \
        [T0 + i * STEP for i in range(FRAMES)]
    assert all(bytes(i.data) == scene(n).tobytes() for n, i in enumerate(images))
    log_times = [m.log_time_ns for m in reader.messages(['/camera/image_raw'])]
    assert log_times[-1] - log_times[0] >= 0.8 * (FRAMES - 1) * STEP  # original timing

    init = tmp_path / 'init.yaml'
    init.write_text('objects:\n'
                    '  disc: {polygon: [[80, 55], [60, 75], [80, 95], [100, 75]]}\n'
                    '  block: {polygon: [[145, 45], [145, 105], [175, 105], [175, 45]]}\n')
    tracked = run('grasp_vision_snakes', 'track_bag', recording, '--init', init, '-o',
                  tmp_path / 'tracked', '--quiet')
    assert tracked.returncode == 0, tracked.stderr
    assert f'{FRAMES} frames of /camera/image_raw' in tracked.stdout
    snakes = [deserialize_message(m.data, PolygonStamped)
              for m in BagReader(tmp_path / 'tracked').messages(['/snakes/disc'])]
    points = np.array([(p.x, p.y) for p in snakes[-1].polygon.points])
    cx = 80 + 2.75 * (FRAMES - 1)
    assert np.abs(np.hypot(points[:, 0] - cx, points[:, 1] - 75) - 30).mean() < 1.5
    assert snakes[-1].header.stamp == images[-1].header.stamp


# -- bag_play -------------------------------------------------------------------------------


def test_play_topics_remap_rate_offset_and_restamp(node_processes, ros_graph, tmp_path):
    bag = write_camera_bag(tmp_path / 'bag')
    images = ros_graph.record(Image, '/replay/image', RELIABLE_10)
    states = ros_graph.record(JointState, '/fma/state', RELIABLE_10)
    commands = ros_graph.record(Float64, '/arm/z_command', RELIABLE_10)
    started = time.time_ns()
    player = node_processes.start(
        'grasp_bags', 'bag_play', bag, '--topics', '/camera/image_raw', 'fma/state',
        '--remap', 'camera/image_raw:=/replay/image', '--rate', 2, '--start-offset', 0.3,
        '--restamp', '--wait-for-subscribers', 1)
    assert wait_exit(player) == 0, player.output()
    played = FRAMES - 3  # the first 0.3 s skipped
    assert f'published {2 * played} messages' in player.output()
    received = images.wait_for(played, timeout=10.0)
    assert len(received) == played
    assert [bytes(m.data) for m in received] == [scene(i).tobytes() for i in range(3, FRAMES)]
    assert len(states.wait_for(played)) == played
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in received]
    assert np.diff(stamps).tolist() == [STEP // 2] * (played - 1)  # differences / rate
    assert started <= stamps[0] <= time.time_ns()  # now, not 2023
    state_stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in states.messages]
    assert state_stamps == stamps  # an image and its state still share a stamp
    assert commands.messages == []  # not among --topics


def test_play_loops_with_the_recorded_qos_until_stopped(node_processes, ros_graph, tmp_path):
    best_effort = default_qos('x')._replace(reliability=QosReliability.BEST_EFFORT, depth=3)
    latched = default_qos('x')._replace(durability=QosDurability.TRANSIENT_LOCAL, depth=1)
    bag = write_camera_bag(tmp_path / 'bag', frames=3, qos={'/fma/state': [best_effort],
                                                            '/supervisor/phase': [latched]})
    states = ros_graph.record(JointState, '/fma/state', qos_profile_sensor_data)
    player = node_processes.start('grasp_bags', 'bag_play', bag, '--loop', '--rate', 3,
                                  '--delay', 0.5)
    states.wait_for(8, timeout=15.0)  # 3 a pass: it went round at least twice
    helper = ros_graph.helper
    (offered,) = helper.get_publishers_info_by_topic('/fma/state')
    assert offered.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    (phase_publisher,) = helper.get_publishers_info_by_topic('/supervisor/phase')
    assert phase_publisher.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    late = ros_graph.record(String, '/supervisor/phase', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert late.wait_for(1, timeout=10.0)[0].data == 'grasp'  # latched for late joiners
    assert player.stop() == 0
    output = player.output()
    assert 'bag_play: published' in output and 'Traceback' not in output


CLOCK_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


def clock_ns(message) -> int:
    return message.clock.sec * 10**9 + message.clock.nanosec


def write_timed_bag(path: Path, seconds: float, hz: float = 10.0) -> Path:
    """A bag of /arm/z_command at ``hz`` for ``seconds`` of bag time from T0."""
    with BagWriter(path) as bag:
        for index in range(int(seconds * hz) + 1):
            bag.write('/arm/z_command', 'std_msgs/msg/Float64', T0 + round(index * 1e9 / hz),
                      serialize_message(Float64(data=float(index))))
    return path


@pytest.mark.parametrize(('rate', 'offset'), [(1.0, 0.0), (2.5, 1.0)])
def test_play_clock_runs_on_the_bags_time_scaled_by_the_rate(
        node_processes, ros_graph, tmp_path, rate, offset):
    """--clock: what a graph with use_sim_time runs on, as with ros2 bag play --clock."""
    bag = write_timed_bag(tmp_path / 'bag', seconds=4.0)
    ticks: list[tuple[int, int]] = []  # (clock, receipt on the monotonic clock), ns

    def heard(message) -> None:
        ticks.append((clock_ns(message), time.monotonic_ns()))
    ros_graph.helper.create_subscription(Clock, '/clock', heard, CLOCK_QOS)
    commands = ros_graph.record(Float64, '/arm/z_command', RELIABLE_10)
    player = node_processes.start('grasp_bags', 'bag_play', bag, '--clock', '--rate', rate,
                                  '--start-offset', offset, '--wait-for-subscribers', 1)
    assert wait_exit(player) == 0, player.output()
    played = commands.wait_for(len(range(int(offset * 10), 41)), timeout=10.0)
    assert played[0].data == offset * 10  # the first message after the offset
    wall_s = (4.0 - offset) / rate
    assert len(ticks) >= 0.6 * 40 * wall_s  # 40 Hz by default (best effort, on loopback)
    clocks = [c for c, _ in ticks]
    assert clocks == sorted(clocks)  # one pass: it never goes back
    assert T0 + offset * 1e9 <= clocks[0] <= T0 + offset * 1e9 + 0.1e9 * rate
    assert clocks[-1] <= T0 + 4 * 10**9
    # bag time advances at the rate: compare each tick with the first one
    (c0, r0), (c1, r1) = ticks[0], ticks[-1]
    assert (c1 - c0) == pytest.approx(rate * (r1 - r0), rel=0.15)
    assert 'published /clock' in player.output()


def test_play_clock_starts_again_with_each_loop(node_processes, ros_graph, tmp_path):
    bag = write_timed_bag(tmp_path / 'bag', seconds=1.0)
    clocks: list[int] = []
    ros_graph.helper.create_subscription(Clock, '/clock', lambda m: clocks.append(clock_ns(m)),
                                         CLOCK_QOS)
    player = node_processes.start('grasp_bags', 'bag_play', bag, '--clock', '100', '--loop',
                                  '--rate', 2, '--delay', 0.5)
    deadline = time.monotonic() + 20.0
    while sum(b < a for a, b in itertools.pairwise(clocks)) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert player.stop() == 0
    jumps = [i + 1 for i, (a, b) in enumerate(itertools.pairwise(clocks)) if b < a]
    assert len(jumps) >= 2, clocks[:5]
    for jump in jumps:  # each pass starts at the bag's start, after its end
        assert clocks[jump] < T0 + 0.1 * 10**9 and clocks[jump - 1] > T0 + 0.8 * 10**9
    one_pass = clocks[jumps[0]:jumps[1]]
    assert len(one_pass) >= 0.6 * 100 * 0.5  # 100 Hz for half a wall second


def test_play_stopped_by_signal_after_signal_exits_0_with_its_summary(
        node_processes, ros_graph, tmp_path):
    bag = write_timed_bag(tmp_path / 'bag', seconds=30.0)
    commands = ros_graph.record(Float64, '/arm/z_command', RELIABLE_10)
    player = node_processes.start('grasp_bags', 'bag_play', bag, '--clock', '--delay', 0.5)
    commands.wait_for(3, timeout=20.0)
    code, sent = player.signal_until_exit(signal.SIGINT)
    output = player.output()
    assert code == 0, output
    assert sent >= 2 and 'bag_play: published' in output and 'Traceback' not in output


def write_mixed_mcap(path: Path, cut: bool = False) -> Path:
    """A bare MCAP: /fma/state with one message whose CDR is cut short, and a JSON channel
    (as Foxglove's own recorders write) that is not ROS 2 at all."""
    with open(path, 'wb') as stream:
        writer = McapWriter(stream, chunk_size=300)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg',
                                        message_definition('sensor_msgs/msg/JointState')[1]
                                        .encode())
        channel = writer.register_channel('/fma/state', 'cdr', schema)
        json_schema = writer.register_schema('Pose', 'jsonschema', b'{}')
        json_channel = writer.register_channel('/pose', 'json', json_schema)
        for index in range(FRAMES):
            t = T0 + index * STEP // 10
            data = serialize_message(JointState(name=['finger1_a'], effort=[float(index)]))
            writer.add_message(channel, log_time=t, publish_time=t,
                               data=data[:10] if index == 4 else data)
            writer.add_message(json_channel, log_time=t, publish_time=t, data=b'{"x": 1}')
        writer.finish()
    if cut:
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return path


def test_play_skips_what_does_not_decode_and_says_why(node_processes, ros_graph, tmp_path):
    states = ros_graph.record(JointState, '/fma/state', RELIABLE_10)
    mixed = write_mixed_mcap(tmp_path / 'mixed.mcap')
    player = node_processes.start('grasp_bags', 'bag_play', mixed,
                                  '--wait-for-subscribers', 1)
    assert wait_exit(player) == 0, player.output()
    output = player.output()
    assert 'skipped 10 messages of /pose (json, jsonschema)' in output
    assert 'skipped 1 messages that did not decode (/fma/state 1)' in output
    assert 'does not decode as sensor_msgs/msg/JointState' in output
    received = states.wait_for(FRAMES - 1)
    assert [m.effort[0] for m in received] == [float(i) for i in range(FRAMES) if i != 4]

    cut = run('grasp_bags', 'bag_play', write_mixed_mcap(tmp_path / 'cut.mcap', cut=True),
              '--delay', 0)
    assert cut.returncode == 1, cut.stderr
    assert 'the bag ends early' in cut.stderr and 'cut off' in cut.stderr


def test_play_refuses_bad_bags_and_arguments_with_one_message(tmp_path):
    missing = run('grasp_bags', 'bag_play', tmp_path / 'nothing')
    assert missing.returncode == 2 and 'no such bag' in missing.stderr
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'not a bag at all' * 20)
    corrupt = run('grasp_bags', 'bag_play', garbage)
    assert corrupt.returncode == 2 and 'not an MCAP file' in corrupt.stderr
    bag = write_camera_bag(tmp_path / 'bag', frames=1)
    unknown = run('grasp_bags', 'bag_play', bag, '--topics', '/nope', '--delay', 0)
    assert unknown.returncode == 2
    assert 'no topic /nope' in unknown.stderr and '/camera/image_raw' in unknown.stderr
    for bad in (['--remap', 'nonsense'], ['--rate', '0']):
        refused = run('grasp_bags', 'bag_play', bag, *bad)
        assert refused.returncode == 2 and ('old:=new' in refused.stderr
                                            or 'positive' in refused.stderr), refused.stderr
    for result in (missing, corrupt, unknown, refused):
        assert 'Traceback' not in result.stderr


# -- bag_record -----------------------------------------------------------------------------


@pytest.mark.parametrize('stop', [signal.SIGTERM, signal.SIGINT])
def test_record_matches_each_publishers_qos_and_closes_on_a_signal(
        node_processes, ros_graph, tmp_path, stop):
    sensor = ros_graph.publisher(JointState, '/sensor', qos_profile_sensor_data)
    latched = ros_graph.publisher(String, '/latched', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    normal = ros_graph.publisher(Float64, '/normal', RELIABLE_10)
    latched.publish(String(data='before the recorder'))
    recording = tmp_path / 'recording'
    recorder = node_processes.start('grasp_bags', 'bag_record', '/sensor', 'latched',
                                    '/normal', '/never', '-o', recording, '--wait', 5.0,
                                    '--compression', 'lz4')
    recorder.wait_for_output('recording /normal', timeout=15.0)
    for publisher in (sensor, latched, normal):
        ros_graph.wait_for_subscribers(publisher)
    for index in range(20):
        sensor.publish(JointState(name=['a'], effort=[float(index)]))
        normal.publish(Float64(data=float(index)))
        time.sleep(0.02)
    recorder.wait_for_output('no publisher of /never seen within 5 s', timeout=15.0)
    time.sleep(0.5)
    os.killpg(recorder.pid, stop)
    assert wait_exit(recorder) == 0
    assert 'wrote' in recorder.output() and 'Traceback' not in recorder.output()

    topics = metadata(recording)
    assert set(topics) == {'/sensor', '/latched', '/normal'}
    qos = {n: t['topic_metadata']['offered_qos_profiles'][0] for n, t in topics.items()}
    assert qos['/sensor']['reliability'] == 'best_effort'
    assert qos['/latched']['durability'] == 'transient_local'
    assert qos['/normal']['reliability'] == 'reliable'
    reader = BagReader(recording)
    assert [deserialize_message(m.data, Float64).data for m in reader.messages(['/normal'])] \
        == [float(i) for i in range(20)]
    assert [deserialize_message(m.data, String).data for m in reader.messages(['/latched'])] \
        == ['before the recorder']
    assert len(list(reader.messages(['/sensor']))) >= 15  # best effort, on loopback
    assert 'recording /sensor (sensor_msgs/msg/JointState, best_effort' in recorder.output()


def test_record_closes_its_bag_completely_while_signals_keep_coming(
        node_processes, ros_graph, tmp_path):
    """A second Ctrl-C used to interrupt the recorder in its last compression (inside
    zstandard), and the bag had no metadata.yaml. Here SIGINT comes every 5 ms until it has
    exited, while it compresses one large zstd chunk."""
    frames, width, height = 30, 640, 480
    camera = ros_graph.publisher(Image, '/camera/image_raw', QoSProfile(
        depth=frames, reliability=ReliabilityPolicy.RELIABLE))
    recording = tmp_path / 'recording'
    recorder = node_processes.start('grasp_bags', 'bag_record', '/camera/image_raw', '-o',
                                    recording, '--compression', 'zstd', '--chunk-size', 64,
                                    '--flush-interval', 600)
    recorder.wait_for_output('recording /camera/image_raw', timeout=15.0)
    ros_graph.wait_for_subscribers(camera)
    noise = np.random.default_rng(1).integers(0, 64, (height, width, 3), dtype=np.uint8)
    for index in range(frames):
        pixels = cv2.resize(scene(index % FRAMES), (width, height)) + noise
        camera.publish(stamped(Image(height=height, width=width, encoding='rgb8',
                                     step=width * 3, data=pixels.tobytes()), index))
        time.sleep(0.05)
    assert camera.wait_for_all_acked(Duration(seconds=10.0))
    time.sleep(1.0)  # taken by the recorder's executor
    code, _ = recorder.signal_until_exit(signal.SIGINT)
    output = recorder.output()
    assert code == 0, output
    assert 'Traceback' not in output and f'wrote {recording}: {frames} messages' in output
    assert 'SIGINT: closing' in output
    ignored = int(output.split('ignored ')[1].split()[0])
    assert ignored >= 2  # signals did come while it closed
    assert metadata(recording)['/camera/image_raw']['message_count'] == frames
    stamps = [deserialize_message(m.data, Image).header.stamp.sec
              for m in BagReader(recording).messages()]
    assert len(stamps) == frames
    assert chunk_compressions(recording) == {'zstd'}  # with its summary: closed completely


def test_record_compresses_with_lz4_by_default_as_the_demo_does(
        node_processes, ros_graph, tmp_path):
    normal = ros_graph.publisher(Float64, '/normal', RELIABLE_10)
    recording = tmp_path / 'recording'
    recorder = node_processes.start('grasp_bags', 'bag_record', '/normal', '-o', recording,
                                    '--max-messages', 5)
    recorder.wait_for_output('recording /normal', timeout=15.0)
    ros_graph.wait_for_subscribers(normal)
    for index in range(5):
        normal.publish(Float64(data=float(index)))
        time.sleep(0.02)
    assert wait_exit(recorder) == 0, recorder.output()
    assert len(list(BagReader(recording).messages())) == 5
    assert chunk_compressions(recording) == {'lz4'}
    help_text = run('grasp_bags', 'bag_record', '--help').stdout
    assert 'default lz4' in help_text


def test_record_without_any_publisher_is_one_error_and_no_bag(tmp_path):
    result = run('grasp_bags', 'bag_record', '/nobody/publishes/this', '-o',
                 tmp_path / 'empty', '--wait', 1)
    assert result.returncode == 2
    assert 'no publisher of /nobody/publishes/this appeared within 1 s' in result.stderr
    assert not (tmp_path / 'empty').exists()
    nothing = run('grasp_bags', 'bag_record', '-o', tmp_path / 'x')
    assert nothing.returncode == 2 and 'name the topics' in nothing.stderr


def test_a_killed_recording_keeps_its_messages_and_plays(node_processes, ros_graph, tmp_path):
    camera = ros_graph.publisher(Image, '/camera/image_raw', QoSProfile(
        depth=5, reliability=ReliabilityPolicy.RELIABLE))
    recording = tmp_path / 'recording'
    recorder = node_processes.start('grasp_bags', 'bag_record', '/camera/image_raw', '-o',
                                    recording, '--flush-interval', 0.2, '--chunk-size', 0.1)
    recorder.wait_for_output('recording /camera/image_raw', timeout=15.0)
    ros_graph.wait_for_subscribers(camera)
    sent = 40
    for index in range(sent):
        image = stamped(Image(height=HEIGHT, width=WIDTH, encoding='rgb8', step=WIDTH * 3,
                              data=scene(index % FRAMES).tobytes()), index)
        camera.publish(image)
        time.sleep(0.02)
    time.sleep(1.0)  # several flush intervals
    os.killpg(recorder.pid, signal.SIGKILL)
    wait_exit(recorder)
    assert not (recording / 'metadata.yaml').exists()
    reader = BagReader(recording)
    kept = [deserialize_message(m.data, Image) for m in reader.messages()]
    assert len(kept) >= sent - 5
    # In order and each one of those sent. A reliable KEEP_LAST(5) publisher may overwrite a
    # few unacknowledged frames on a loaded machine (CI saw frames 1-4 go), which the count
    # above allows: asking for them to be the first len(kept) sent contradicted it.
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in kept]
    assert stamps == sorted(set(stamps))
    assert set(stamps) <= {T0 + i * STEP for i in range(sent)}

    replay = ros_graph.record(Image, '/camera/image_raw', RELIABLE_10)
    player = node_processes.start('grasp_bags', 'bag_play', recording, '--rate', 4,
                                  '--wait-for-subscribers', 1)
    assert wait_exit(player) in (0, 1), player.output()  # 1: its last chunk was cut off
    assert 'no metadata.yaml' in player.output()
    assert len(replay.wait_for(len(kept), timeout=15.0)) >= len(kept)

    # one command makes it a complete bag: metadata.yaml and MCAP files with their summary
    repaired = run('grasp_bags', 'bag_record', '--repair', recording)
    assert repaired.returncode == 0, repaired.stderr
    assert f'repaired {recording}: {len(kept)} messages' in repaired.stdout
    assert 'metadata.yaml: written' in repaired.stderr
    topic = metadata(recording)['/camera/image_raw']
    assert topic['message_count'] == len(kept)
    assert topic['topic_metadata']['type'] == 'sensor_msgs/msg/Image'
    (offered,) = topic['topic_metadata']['offered_qos_profiles']  # the publisher's
    assert offered['reliability'] == 'reliable'  # (discovery does not tell the depth)
    assert chunk_compressions(recording) == {'lz4'}  # bag_record's default, kept
    after = BagReader(recording)
    assert after.notes == [] and after.warnings == []
    assert [deserialize_message(m.data, Image).header.stamp for m in after.messages()] == \
        [m.header.stamp for m in kept]
    again = run('grasp_bags', 'bag_record', '--repair', recording)
    assert again.returncode == 0 and 'complete already' in again.stdout
    replay_count = len(replay.messages)
    player = node_processes.start('grasp_bags', 'bag_play', recording, '--rate', 4,
                                  '--wait-for-subscribers', 1)
    assert wait_exit(player) == 0, player.output()
    assert 'note' not in player.output() and 'warning' not in player.output()
    assert len(replay.wait_for(replay_count + len(kept), timeout=15.0)) >= \
        replay_count + len(kept)


def test_repair_of_a_cut_off_copy_and_what_it_refuses(tmp_path):
    source = write_camera_bag(tmp_path / 'source', frames=20)
    copy = tmp_path / 'copy'
    copy.mkdir()
    (storage,) = source.glob('*.mcap')
    with open(storage, 'rb') as stream:  # the copy ends half-way into the last chunk
        last = make_reader(stream).get_summary().chunk_indexes[-1]
    size = last.chunk_start_offset + last.chunk_length // 2
    (copy / 'copy_0.mcap').write_bytes(storage.read_bytes()[:size])
    repaired = run('grasp_bags', 'bag_record', '--repair', copy)
    assert repaired.returncode == 0, repaired.stderr
    assert 'copy_0.mcap: cut off' in repaired.stderr
    assert 'the cut-off originals are kept: copy_0.mcap.orig' in repaired.stdout
    assert (copy / 'copy_0.mcap.orig').stat().st_size == size
    count = metadata(copy)['/camera/image_raw']['message_count']
    assert 0 < count < 20
    assert len(list(BagReader(copy).messages(['/camera/image_raw']))) == count

    garbage = tmp_path / 'garbage'
    garbage.mkdir()
    (garbage / 'garbage_0.mcap').write_bytes(b'not a bag' * 10)
    for bad, message in (([tmp_path / 'missing'], 'no such bag'),
                         ([garbage], 'not an MCAP file'),
                         ([copy, '/topic'], 'takes no topics'),
                         ([copy, '-o', tmp_path / 'x'], 'takes no topics')):
        refused = run('grasp_bags', 'bag_record', '--repair', *bad)
        assert refused.returncode == 2 and message in refused.stderr, refused.stderr
        assert 'Traceback' not in refused.stderr
