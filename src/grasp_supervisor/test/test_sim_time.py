"""The installed supervisor with ``use_sim_time``: its time-outs run on /clock (issue 15).

A bag replayed on its own clock, paused or slower than real time, must not fail a run by
the vision or phase time-out; sim time moving on must.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_runtime.qos import LATCHED

pytestmark = pytest.mark.integration

VISION_TIMEOUT_S = 1.0



def _stamp_s(array: DiagnosticArray) -> float:
    return array.header.stamp.sec + array.header.stamp.nanosec * 1e-9


def test_a_paused_clock_trips_no_timeout_and_sim_time_does(node_processes, ros_graph,
                                                           sim_clock):
    phases = ros_graph.record(String, 'supervisor/phase', LATCHED)
    statuses = ros_graph.record(DiagnosticArray, 'supervisor/status')
    node_processes.start('grasp_supervisor', 'supervisor', parameters={
        'use_sim_time': True, 'tasks': ['touch'], 'vision_timeout_s': VISION_TIMEOUT_S,
        'touch.timeout_s': 2.0, 'status_rate_hz': 20.0})
    phases.wait_for(1, timeout=20.0)
    # before the first /clock, ROS time reads 0: a run started now would time out at once
    refused = ros_graph.call(Trigger, 'supervisor/start', Trigger.Request())
    assert not refused.success and 'no /clock has arrived yet' in refused.message

    sim_clock.set_rate(1.0)
    sim_clock.start()  # the supervisor runs on sim time once its status is stamped with it
    statuses.wait_for(1, timeout=20.0, predicate=lambda m: _stamp_s(m) >= 100.0)
    sim_clock.set_rate(0.0)  # paused, still publishing the same time
    paused_at = sim_clock.now()
    started = ros_graph.call(Trigger, 'supervisor/start', Trigger.Request())
    assert started.success, started.message
    phases.wait_for(1, predicate=lambda m: m.data == 'touch')

    time.sleep(3 * VISION_TIMEOUT_S)  # no frame at all, longer than both time-outs
    assert [m.data for m in phases.messages] == ['idle', 'touch']

    sim_clock.advance(0.5 * VISION_TIMEOUT_S)  # stepped, still within the time-out
    time.sleep(0.5)
    assert phases.messages[-1].data == 'touch'
    sim_clock.set_rate(0.5)  # replayed at half speed: the time-out trips on sim time
    failed = phases.wait_for(1, timeout=10.0, predicate=lambda m: m.data == 'failed')
    assert failed
    final = statuses.wait_for(1, timeout=5.0, predicate=lambda m: m.status[0].message.startswith(
        'failed'))[-1]
    message = final.status[0].message
    assert 'no /snakes/finger1' in message and 'vision_timeout_s' in message, message
    assert _stamp_s(final) - paused_at < 2.0 * VISION_TIMEOUT_S  # sim seconds, not wall
