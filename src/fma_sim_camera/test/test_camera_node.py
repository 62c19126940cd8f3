"""The camera node: in-process for its behaviour, installed (as ros2 run starts it) for the rest."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
import time

import cv2
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PolygonStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
import yaml

from fma_sim_camera import camera_node
from fma_sim_camera.camera_node import CameraNode
from fma_sim_camera.scenario import load_scenario
from grasp_common.polygons import signed_area

TIMEOUT = 20.0


def stamp(msg) -> tuple[int, int]:
    return (msg.header.stamp.sec, msg.header.stamp.nanosec)


def as_array(msg: Image) -> np.ndarray:
    return np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.width, 3)


def points(msg: PolygonStamped) -> np.ndarray:
    return np.array([(p.x, p.y) for p in msg.polygon.points])


def diagnostics_values(msg: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values}


def start_camera(ros_graph, **parameters) -> CameraNode:
    overrides = [Parameter(name, value=value) for name, value in parameters.items()]
    return ros_graph.add_node(CameraNode, parameter_overrides=overrides)


start_sim = start_camera  # source defaults to sim


def test_installed_sim_publishes_images_info_and_truth_with_one_stamp(node_processes,
                                                                      ros_graph):
    names = ('finger1', 'finger2', 'bolt')
    images = ros_graph.record(Image, 'camera/image_raw')
    infos = ros_graph.record(CameraInfo, 'camera/camera_info')
    truths = {n: ros_graph.record(PolygonStamped, f'sim/ground_truth/{n}') for n in names}
    node_processes.start('fma_sim_camera', 'camera',
                         parameters={'scenario': 'grasp_extract', 'framerate': 20})
    image = images.wait_for(3, timeout=TIMEOUT)[-1]
    key = stamp(image)
    info = infos.wait_for(1, timeout=5.0, predicate=lambda m: stamp(m) == key)[0]
    for name in names:
        truth = truths[name].wait_for(1, timeout=5.0, predicate=lambda m: stamp(m) == key)[0]
        polygon = points(truth)
        assert truth.header.frame_id == 'camera_optical_frame'
        assert len(polygon) >= 4 and signed_area(polygon) < 0.0
        assert all(p.z == 0.0 for p in truth.polygon.points)
    assert (image.width, image.height, image.encoding, image.step) == (640, 480, 'rgb8', 1920)
    assert len(image.data) == 640 * 480 * 3
    assert image.header.frame_id == info.header.frame_id == 'camera_optical_frame'
    assert (info.width, info.height) == (640, 480)
    k = np.array(info.k).reshape(3, 3)
    assert k[0, 0] == pytest.approx(640.0) and k[0, 2] == pytest.approx(319.5)
    assert k[1, 2] == pytest.approx(239.5) and k[2, 2] == 1.0
    # What the image shows is what the truth says: the bolt's colour at its centre.
    bolt = points(truths['bolt'].messages[-1]).mean(axis=0)
    pixel = as_array(image)[int(bolt[1]), int(bolt[0])].astype(int)
    expected = np.array(load_scenario('grasp_extract').object('bolt').color)
    assert np.abs(pixel - expected).max() < 60


def test_frames_go_out_as_jpeg_too_while_someone_subscribes(ros_graph, monkeypatch):
    """camera/image_raw/compressed, as image_transport's compressed transport: what the demo
    records (25 KB a frame instead of 900 KB), encoded only while subscribed."""
    encoded = []
    original = camera_node.compressed_image_message

    def counting(*args, **kwargs):
        encoded.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(camera_node, 'compressed_image_message', counting)
    start_sim(ros_graph, scenario='touch', framerate=30.0)
    raw = ros_graph.record(Image, 'camera/image_raw')
    raw.wait_for(5, timeout=TIMEOUT)
    assert encoded == []  # nobody asked for it: no JPEG work
    compressed = ros_graph.record(CompressedImage, 'camera/image_raw/compressed')
    jpeg = compressed.wait_for(3, timeout=TIMEOUT)[-1]
    same = raw.wait_for(1, timeout=5.0, predicate=lambda m: stamp(m) == stamp(jpeg))[0]
    assert jpeg.format == 'rgb8; jpeg compressed bgr8'
    assert jpeg.header.frame_id == same.header.frame_id == 'camera_optical_frame'
    assert len(jpeg.data) < len(same.data) / 10
    decoded = cv2.cvtColor(cv2.imdecode(np.frombuffer(bytes(jpeg.data), np.uint8),
                                        cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    assert decoded.shape == (480, 640, 3)
    assert np.abs(decoded.astype(int) - as_array(same)).mean() < 3.0


def test_pressures_and_arm_commands_drive_the_world(ros_graph):
    start_sim(ros_graph, scenario='touch', framerate=30.0)
    finger = ros_graph.record(PolygonStamped, 'sim/ground_truth/finger1')
    block = ros_graph.record(PolygonStamped, 'sim/ground_truth/block')
    rest = points(finger.wait_for(2, timeout=TIMEOUT)[-1])
    state = ros_graph.publisher(JointState, 'fma/state')
    ros_graph.wait_for_subscribers(state)

    def press(pressure: float) -> None:
        state.publish(JointState(name=['finger1_a', 'finger1_b', 'finger1_c'],
                                 effort=[pressure, 0.0, 0.0]))

    press(60e3)
    bent = points(finger.wait_for(1, timeout=TIMEOUT, predicate=lambda m: points(m)[:, 0].max()
                                  > rest[:, 0].max() + 20)[0])
    # Bad messages are refused and change nothing; the node keeps publishing.
    state.publish(JointState(name=['finger1_a'], effort=[float('nan')]))
    state.publish(JointState(name=['finger1_a', 'finger1_b'], effort=[250e3]))
    state.publish(JointState(name=['finger9_z'], effort=[1.0]))
    count = len(finger.messages)
    later = finger.wait_for(count + 10, timeout=TIMEOUT)[-1]
    np.testing.assert_allclose(points(later), bent, atol=1e-6)
    # Enough pressure: the finger touches the block and stays out of it.
    press(150e3)
    touching = finger.wait_for(1, timeout=TIMEOUT, predicate=lambda m: points(m)[:, 0].max()
                               > points(block.messages[-1])[:, 0].min() - 1.0)[0]
    block_left = points(block.messages[-1])[:, 0].min()
    assert points(touching)[:, 0].max() <= block_left + 1e-6
    # The arm goes up at its speed limit (20 mm/s = 80 px/s here).
    arm = ros_graph.publisher(Float64, 'arm/z_command')
    ros_graph.wait_for_subscribers(arm)
    press(0.0)
    top = rest[:, 1].min()
    arm.publish(Float64(data=0.01))
    raised = finger.wait_for(1, timeout=TIMEOUT,
                             predicate=lambda m: points(m)[:, 1].min() < top - 39.9)[0]
    assert points(raised)[:, 1].min() == pytest.approx(top - 40.0, abs=0.1)
    arm.publish(Float64(data=float('inf')))  # refused
    count = len(finger.messages)
    assert points(finger.wait_for(count + 5, timeout=TIMEOUT)[-1])[:, 1].min() == \
        pytest.approx(top - 40.0, abs=0.1)
    # Reset: everything back where it started.
    response = ros_graph.call(Trigger, 'sim/reset', Trigger.Request())
    assert response.success
    arm.publish(Float64(data=0.0))
    count = len(finger.messages)
    back = finger.wait_for(count + 3, timeout=TIMEOUT)[-1]
    np.testing.assert_allclose(points(back), rest, atol=1e-6)


def test_run_time_parameters_are_checked(ros_graph):
    node = start_sim(ros_graph, scenario='touch', framerate=30.0)
    ros_graph.record(Image, 'camera/image_raw').wait_for(1, timeout=TIMEOUT)

    def set_one(name, value):
        return node.set_parameters([Parameter(name, value=value)])[0]

    result = set_one('scenario', 'nope')
    assert not result.successful and "no scenario named 'nope'" in result.reason
    assert not set_one('framerate', 1000.0).successful  # out of its range
    assert not set_one('frame_id', '').successful
    assert not set_one('source', 'device').successful  # read-only
    assert not set_one('seed', -1).successful
    assert set_one('scenario', 'grasp_extract').successful
    bolt = ros_graph.record(PolygonStamped, 'sim/ground_truth/bolt')
    assert len(points(bolt.wait_for(1, timeout=TIMEOUT)[0])) == 6
    assert set_one('seed', 4).successful
    info = ros_graph.record(DiagnosticArray, '/diagnostics')
    values = diagnostics_values(info.wait_for(
        1, timeout=TIMEOUT, predicate=lambda m: diagnostics_values(m).get('seed') == '4')[0])
    assert values['scenario'] == 'grasp_extract' and values['source'] == 'sim'


def test_a_bad_scenario_is_one_error_not_a_crash(ros_graph):
    node = start_sim(ros_graph, scenario='no_such_scenario')
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    status = diagnostics.wait_for(1, timeout=TIMEOUT)[0].status[0]
    assert status.level == status.ERROR
    assert "no scenario named 'no_such_scenario'" in status.message
    images = ros_graph.record(Image, 'camera/image_raw')
    # It recovers when given a good one.
    assert node.set_parameters([Parameter('scenario', value='slip')])[0].successful
    assert images.wait_for(2, timeout=TIMEOUT)[0].width == 640


def write_video(path: Path, frames: int) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*'MJPG'), 25.0, (96, 64))
    for i in range(frames):
        writer.write(np.full((64, 96, 3), 20 * i, np.uint8))
    writer.release()
    return path


def test_installed_camera_plays_a_video_file_in_a_loop(node_processes, ros_graph, tmp_path):
    clip = write_video(tmp_path / 'clip.avi', frames=10)
    images = ros_graph.record(Image, 'camera/image_raw')
    infos = ros_graph.record(CameraInfo, 'camera/camera_info')
    node_processes.start('fma_sim_camera', 'camera',
                         parameters={'source': 'file', 'file': str(clip), 'framerate': 40.0})
    received = images.wait_for(16, timeout=TIMEOUT)
    numbers = [round(float(as_array(m).mean()) / 20.0) for m in received]
    steps = {(b - a) % 10 for a, b in itertools.pairwise(numbers)}
    assert steps == {1}  # in order, every frame, wrapping from 9 to 0
    assert all((m.width, m.height, m.encoding) == (96, 64, 'rgb8') for m in received)
    key = stamp(received[-1])
    info = infos.wait_for(1, timeout=5.0, predicate=lambda m: stamp(m) == key)[0]
    assert (info.width, info.height) == (96, 64)


def test_installed_camera_plays_an_image_folder_once(node_processes, ros_graph, tmp_path):
    frames = 60  # six seconds at 10 fps: the first ones may go out before discovery
    for i in range(frames):
        cv2.imwrite(str(tmp_path / f'{i:02d}.png'), np.full((48, 64, 3), 4 * i, np.uint8))
    images = ros_graph.record(Image, 'camera/image_raw')
    camera = node_processes.start('fma_sim_camera', 'camera', parameters={
        'source': 'file', 'file': str(tmp_path), 'framerate': 10.0, 'loop': False})
    camera.wait_for_output('no more frames', timeout=TIMEOUT)
    time.sleep(0.3)
    count = len(images.messages)
    numbers = [round(float(as_array(m).mean()) / 4.0) for m in images.messages]
    assert numbers, 'no image arrived'
    assert numbers == list(range(numbers[0], frames))  # in name order, to the last one
    time.sleep(0.3)
    assert len(images.messages) == count  # and then no more
    assert camera.running()
    assert camera.output().count('no camera_info_url') == 1  # said once, at start


def test_installed_camera_survives_a_missing_device(node_processes, ros_graph):
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    camera = node_processes.start('fma_sim_camera', 'camera', parameters={
        'source': 'device', 'video_device': '/dev/video93', 'retry_initial': 0.2,
        'retry_max': 0.4})
    output = camera.wait_for_output('retrying in', timeout=TIMEOUT)
    assert 'video device /dev/video93 does not exist' in output
    message = diagnostics.wait_for(1, timeout=TIMEOUT, predicate=lambda m: int(
        diagnostics_values(m).get('attempts', '0')) >= 3)[-1]
    status = message.status[0]
    assert status.level == status.ERROR and 'does not exist' in status.message
    values = diagnostics_values(message)
    assert values['open'] == 'False' and values['device'] == '/dev/video93'
    assert camera.running()
    errors = [line for line in camera.output().splitlines() if line.startswith('[ERROR]')]
    assert len(errors) == 1  # one clear error, then quieter reminders while it lasts
    assert 'Traceback' not in camera.output()
    assert not math.isnan(float(values['achieved_rate']))


def image_folder(path: Path, count: int = 5, size: tuple[int, int] = (96, 64)) -> Path:
    path.mkdir()
    for i in range(count):
        cv2.imwrite(str(path / f'{i:02d}.png'), np.full((size[1], size[0], 3), 30 * i, np.uint8))
    return path


def calibration_file(path: Path, width: int = 96, height: int = 64) -> Path:
    path.write_text(yaml.safe_dump({
        'image_width': width, 'image_height': height, 'camera_name': 'bench_cam',
        'camera_matrix': {'rows': 3, 'cols': 3,
                          'data': [101.5, 0.0, 47.25, 0.0, 102.0, 31.75, 0.0, 0.0, 1.0]},
        'distortion_model': 'plumb_bob',
        'distortion_coefficients': {'rows': 1, 'cols': 5,
                                    'data': [-0.125, 0.0625, 0.001, -0.002, 0.0]},
        'rectification_matrix': {'rows': 3, 'cols': 3,
                                 'data': [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]},
        'projection_matrix': {'rows': 3, 'cols': 4, 'data': [
            99.0, 0.0, 47.0, 0.0, 0.0, 100.0, 31.5, 0.0, 0.0, 0.0, 1.0, 0.0]},
    }))
    return path


def camera_status(ros_graph):
    """The first /diagnostics status after some frames went out."""
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    return diagnostics.wait_for(1, timeout=TIMEOUT, predicate=lambda m: int(
        diagnostics_values(m).get('frames_published', '0')) > 0)[0].status[0]


def test_file_source_publishes_the_calibration_of_camera_info_url(ros_graph, tmp_path):
    folder = image_folder(tmp_path / 'frames')
    calibration = calibration_file(tmp_path / 'bench cam.yaml')
    infos = ros_graph.record(CameraInfo, 'camera/camera_info')
    start_camera(ros_graph, source='file', file=str(folder), framerate=20.0,
              camera_info_url='file://' + str(calibration).replace(' ', '%20'))
    info = infos.wait_for(2, timeout=TIMEOUT)[-1]
    assert (info.width, info.height, info.distortion_model) == (96, 64, 'plumb_bob')
    assert list(info.k) == [101.5, 0.0, 47.25, 0.0, 102.0, 31.75, 0.0, 0.0, 1.0]
    assert list(info.d) == [-0.125, 0.0625, 0.001, -0.002, 0.0]
    assert list(info.r) == [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    assert list(info.p) == [99.0, 0.0, 47.0, 0.0, 0.0, 100.0, 31.5, 0.0, 0.0, 0.0, 1.0, 0.0]
    status = camera_status(ros_graph)
    assert status.level == status.OK and 'uncalibrated' not in status.message
    values = {kv.key: kv.value for kv in status.values}
    assert values['calibration'] == f'{calibration} (bench_cam, 96x64)'


def test_without_camera_info_url_the_status_says_uncalibrated(ros_graph, tmp_path):
    folder = image_folder(tmp_path / 'frames')
    infos = ros_graph.record(CameraInfo, 'camera/camera_info')
    start_camera(ros_graph, source='file', file=str(folder), framerate=20.0)
    info = infos.wait_for(1, timeout=TIMEOUT)[0]
    assert list(info.k) == [96.0, 0.0, 47.5, 0.0, 96.0, 31.5, 0.0, 0.0, 1.0]  # as before
    assert list(info.d) == [0.0] * 5
    status = camera_status(ros_graph)
    assert status.level == status.OK
    assert 'uncalibrated: approximate K' in status.message
    values = {kv.key: kv.value for kv in status.values}
    assert values['calibration'] == \
        'none (approximate K from the image size; set camera_info_url)'


def test_a_calibration_of_another_size_is_published_with_a_warning(ros_graph, tmp_path):
    """The shipped example (640x480, package:// URL) with 96x64 frames."""
    folder = image_folder(tmp_path / 'frames')
    infos = ros_graph.record(CameraInfo, 'camera/camera_info')
    start_camera(ros_graph, source='file', file=str(folder), framerate=20.0,
              camera_info_url='package://fma_sim_camera/config/camera_info_example.yaml')
    info = infos.wait_for(1, timeout=TIMEOUT)[0]
    assert (info.width, info.height) == (640, 480) and info.k[0] == pytest.approx(628.4)
    status = camera_status(ros_graph)
    assert status.level == status.WARN
    assert 'is for 640x480 images but the frames are 96x64' in status.message


def test_a_bad_camera_info_url_is_an_approximate_k_and_a_warning(ros_graph, tmp_path):
    folder = image_folder(tmp_path / 'frames')
    images = ros_graph.record(Image, 'camera/image_raw')
    infos = ros_graph.record(CameraInfo, 'camera/camera_info')
    start_camera(ros_graph, source='file', file=str(folder), framerate=20.0,
              camera_info_url=str(tmp_path / 'missing.yaml'))
    assert images.wait_for(1, timeout=TIMEOUT)  # the frames still go out
    assert infos.wait_for(1, timeout=TIMEOUT)[0].k[0] == 96.0
    status = camera_status(ros_graph)
    assert status.level == status.WARN and 'camera_info_url failed' in status.message
    values = {kv.key: kv.value for kv in status.values}
    assert 'missing.yaml does not exist' in values['calibration']
