"""The sample bags of bags/ are what their README says, and they drive the tracker.

Offline through track_bag, and live: bag_play of a sample bag into the snake_tracker node.
"""

from __future__ import annotations

import contextlib
from pathlib import Path
import subprocess

import cv2
from geometry_msgs.msg import PolygonStamped
import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from grasp_bags.reader import BagReader
from grasp_testing.processes import installed_executable

pytestmark = pytest.mark.integration

BAGS = Path(__file__).resolve().parents[3] / 'bags'
SAMPLES = {
    'touch': ('/camera/image_raw', 'sensor_msgs/msg/Image', 35, ['finger1', 'block']),
    'grasp_extract': ('/camera/image_raw/compressed', 'sensor_msgs/msg/CompressedImage', 75,
                      ['finger1', 'finger2', 'bolt']),
    'grasp_extract_realistic': ('/camera/image_raw/compressed',
                                'sensor_msgs/msg/CompressedImage', 75,
                                ['finger1', 'finger2', 'bolt']),
}


@pytest.mark.parametrize('name', list(SAMPLES))
def test_sample_bags_hold_what_the_readme_says_and_track(tmp_path, name):
    image_topic, image_type, frames, parts = SAMPLES[name]
    bag = BAGS / name
    assert sum(f.stat().st_size for f in bag.iterdir()) < 6e6  # a few MB at most
    reader = BagReader(bag)
    topics = {t.topic: (t.msgtype, t.count) for t in reader.topics}
    assert topics[image_topic] == (image_type, frames)
    assert topics['/camera/camera_info'][1] == frames
    assert topics['/fma/state'][1] == frames
    for part in parts:
        assert topics[f'/sim/ground_truth/{part}'] == ('geometry_msgs/msg/PolygonStamped', frames)
    command = [str(installed_executable('grasp_vision_snakes', 'track_bag')), str(bag),
               '--params', str(BAGS / f'{name}_tracker.yaml'), '-o', str(tmp_path / 'out'),
               '--quiet']
    result = subprocess.run(command, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert f'{frames} frames of {image_topic}' in result.stdout
    for part in parts:
        assert f'{part}: tracking {frames}, degraded 0, lost 0' in result.stdout
    assert 'ignoring' not in result.stderr


def test_bag_play_of_a_sample_drives_the_live_tracker(node_processes, ros_graph):
    reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    finger = ros_graph.record(PolygonStamped, '/snakes/finger1', reliable)
    block = ros_graph.record(PolygonStamped, '/snakes/block', reliable)
    node_processes.start('grasp_vision_snakes', 'snake_tracker',
                         params_files=[BAGS / 'touch_tracker.yaml'])
    ros_graph.wait_for_publishers('/snakes/finger1', timeout=20.0)
    player = node_processes.start('grasp_bags', 'bag_play', BAGS / 'touch', '--topics',
                                  '/camera/image_raw', '--wait-for-subscribers', 1)
    assert player.process.wait(timeout=30.0) == 0, player.output()
    # The tracker takes the freshest frames (best effort, depth 2): on a loaded machine
    # it may skip one, as it would a live camera's. Nearly every played frame is tracked.
    images = BagReader(BAGS / 'touch').messages(['/camera/image_raw'])
    assert sum(1 for _ in images) == 35
    with contextlib.suppress(TimeoutError):
        finger.wait_for(35, timeout=5.0)
    snakes = finger.messages
    assert len(snakes) >= 32
    stamps = [m.header.stamp for m in snakes]
    assert len({(s.sec, s.nanosec) for s in stamps}) == len(snakes)  # one snake per frame
    assert [m.header.stamp for m in block.wait_for(len(snakes), timeout=5.0)] == stamps
    truth = [deserialize_message(m.data, PolygonStamped) for m in BagReader(
        BAGS / 'touch').messages(['/sim/ground_truth/finger1'])]
    outline = np.array([(p.x, p.y) for p in truth[-1].polygon.points], np.float32)
    assert truth[-1].header.stamp == stamps[-1]  # the stamps of the bag, not replaced
    error = np.mean([abs(cv2.pointPolygonTest(outline, (p.x, p.y), True))
                     for p in snakes[-1].polygon.points])
    assert error < 1.5  # px from the true outline of the bent finger
