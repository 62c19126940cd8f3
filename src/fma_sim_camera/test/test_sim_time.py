"""The installed camera with ``use_sim_time``: frames, stamps and the rate it reports follow
/clock (issue 15). A replay at half speed is 30 fps of sim time, not a camera too slow."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from sensor_msgs.msg import Image

pytestmark = pytest.mark.integration



def _seconds(message) -> float:
    return message.header.stamp.sec + message.header.stamp.nanosec * 1e-9


def _values(array: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in array.status[0].values}


def test_frames_and_the_reported_rate_run_on_sim_time(node_processes, ros_graph, sim_clock):
    images = ros_graph.record(Image, 'camera/image_raw')
    diagnostics = ros_graph.record(DiagnosticArray, '/diagnostics')
    sim_clock.set_rate(0.5)
    sim_clock.start()
    node_processes.start('fma_sim_camera', 'camera', parameters={
        'use_sim_time': True, 'framerate': 30.0, 'image_width': 160, 'image_height': 120})
    # the rate is measured over 2 s of sim time: wait for the diagnostics after that
    report = diagnostics.wait_for(1, timeout=30.0, predicate=lambda m: int(
        _values(m).get('frames_published', 0)) > 75)[-1]
    values = _values(report)
    assert report.status[0].level == DiagnosticStatus.OK, report.status[0].message
    assert float(values['achieved_rate']) == pytest.approx(30.0, rel=0.15)
    assert 100.0 < _seconds(images.messages[-1]) < sim_clock.now() + 0.1  # sim time stamps

    sim_clock.set_rate(0.0)  # paused: no frames
    time.sleep(0.3)
    count = len(images.messages)
    time.sleep(1.0)
    assert len(images.messages) == count
    sim_clock.set_rate(1.0)
    images.wait_for(count + 3, timeout=10.0)
