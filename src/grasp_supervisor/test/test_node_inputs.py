"""What the supervisor node makes of its inputs' faults (issue 15): late contacts are no
stale stamps, a stall names the input that went quiet, oversize polygons are dropped unread."""

from __future__ import annotations

import struct
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Point32, PolygonStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from grasp_common.chambers import CHAMBER_NAMES
from grasp_common.stamps import ns_to_sec_nanosec, stamp_to_ns
from grasp_runtime.qos import LATCHED as PHASE_QOS
from grasp_supervisor.supervisor_node import SupervisorNode, ns_to_stamp

OBJECTS = ('finger1', 'block')
ALL = (*OBJECTS, 'contacts')


class Inputs:
    """The tracker's, contact monitor's and driver's messages, one source at a time."""

    def __init__(self, graph) -> None:
        self.graph = graph
        self.snakes = {n: graph.publisher(PolygonStamped, f'snakes/{n}') for n in OBJECTS}
        self.contacts = graph.publisher(JointState, 'contacts')
        self.state = graph.publisher(JointState, 'fma/state')
        self.status = graph.publisher(DiagnosticArray, 'snakes/status')

    def wait_for(self, subscribers: int = 1) -> None:
        for pub in (*self.snakes.values(), self.contacts, self.state, self.status):
            self.graph.wait_for_subscribers(pub, subscribers, timeout=20.0)

    def snake(self, name: str, stamp_ns: int, polygon: np.ndarray) -> None:
        msg = PolygonStamped()
        msg.header.stamp = ns_to_stamp(stamp_ns)
        msg.polygon.points = [Point32(x=float(x), y=float(y)) for x, y in polygon]
        self.snakes[name].publish(msg)

    def contact(self, stamp_ns: int, distance: float) -> None:
        msg = JointState(name=['finger1|block'], position=[distance], velocity=[0.0])
        msg.header.stamp = ns_to_stamp(stamp_ns)
        self.contacts.publish(msg)

    def pressures(self, stamp_ns: int) -> None:
        msg = JointState(name=list(CHAMBER_NAMES), effort=[0.0] * len(CHAMBER_NAMES))
        msg.header.stamp = ns_to_stamp(stamp_ns)
        self.state.publish(msg)
        status = DiagnosticArray()
        status.header.stamp = msg.header.stamp
        status.status = [DiagnosticStatus(level=DiagnosticStatus.OK, name=f'snake_tracker/{n}',
                                          hardware_id=n, message='tracking') for n in OBJECTS]
        self.status.publish(status)

    def frame(self, obs, send=ALL) -> None:
        """One frame of ``obs`` (world_kit): the pressures and statuses, and of the snakes
        and contacts only the sources in ``send``."""
        self.pressures(obs.stamp_ns)
        for name in OBJECTS:
            if name in send:
                self.snake(name, obs.stamp_ns, obs.snakes[name])
        if 'contacts' in send:
            self.contact(obs.stamp_ns, obs.contacts[frozenset(OBJECTS)].distance_px)


def _status_values(recorder) -> dict[str, str]:
    return {kv.key: kv.value for kv in recorder.messages[-1].status[0].values}


@pytest.mark.integration
def test_late_contacts_raise_no_stale_warning_and_a_stuck_stamp_does(node_processes, ros_graph,
                                                                       world_kit):
    """B1: the launch's order (contacts after the next frame's first snake) is no fault."""
    statuses = ros_graph.record(DiagnosticArray, 'supervisor/status')
    inputs = Inputs(ros_graph)
    process = node_processes.start('grasp_supervisor', 'supervisor',
                                   parameters={'tasks': ['touch'], 'status_rate_hz': 20.0})
    process.wait_for_output('supervisor ready', timeout=20.0)
    inputs.wait_for()
    world = world_kit.touch_world()
    previous = None
    for _ in range(30):
        obs = world.observe()
        inputs.frame(obs, send=OBJECTS)
        # Two topics have no order between them: the late contacts follow the next frame's
        # snakes by 30 ms, and the frames come at 16 a second, so that on a loaded machine
        # too they arrive after them and none is lost from a queue (failed once in CI at
        # 30 frames a second with 16 ms between them).
        time.sleep(0.03)
        if previous is not None:
            inputs.frame(previous, send=('contacts',))  # late: the next frame has begun
        previous = obs
        time.sleep(1 / 30)
    statuses.wait_for(1, timeout=10.0, predicate=lambda m: any(
        kv.key == 'late_messages' and int(kv.value) >= 20 for kv in m.status[0].values))
    values = _status_values(statuses)
    assert int(values['frames_assembled']) >= 25
    assert 'not advancing' not in process.output()
    # a publisher stuck on one stamp is still reported, by topic
    stuck = previous
    for _ in range(8):
        obs = world.observe()
        inputs.snake('finger1', obs.stamp_ns, obs.snakes['finger1'])
        inputs.snake('block', stuck.stamp_ns, stuck.snakes['block'])
        time.sleep(1 / 30)
    out = process.wait_for_output('snakes/block: stamps are not advancing', timeout=10.0)
    assert 'snakes/finger1: stamps' not in out
    assert 'Traceback' not in out


def _touching(ros_graph, world_kit, **parameters):
    node = ros_graph.add_node(SupervisorNode, parameter_overrides=[
        Parameter(k, value=v) for k, v in {'tasks': ['touch'], **parameters}.items()])
    phases = ros_graph.record(String, 'supervisor/phase', PHASE_QOS)
    commands = ros_graph.record(JointState, 'fma/command')
    inputs = Inputs(ros_graph)
    inputs.wait_for()
    assert ros_graph.call(Trigger, 'supervisor/start', Trigger.Request()).success
    return node, phases, commands, inputs, world_kit.touch_world()


@pytest.mark.parametrize(('quiet', 'expected'), [
    (ALL, 'no /snakes/finger1 for '),  # the tracker died: the contact monitor falls silent
    (('block',), 'no /snakes/block for '),  # one snake lost, without an ERROR status
])
def test_a_stall_names_the_quiet_inputs_not_the_camera(ros_graph, world_kit, quiet, expected):
    """B2: the camera runs on (pressures and statuses keep coming), the snakes stop."""
    node, phases, _, inputs, world = _touching(ros_graph, world_kit, vision_timeout_s=0.5)
    for _ in range(5):
        inputs.frame(world.observe())
        time.sleep(1 / 30)
    deadline = time.monotonic() + 10.0
    while node.logic.phase.value == 'touch' and time.monotonic() < deadline:
        inputs.frame(world.observe(), send=[s for s in ALL if s not in quiet])
        time.sleep(1 / 30)
    phases.wait_for(1, predicate=lambda m: m.data == 'failed')
    reason = node.logic.reason
    assert reason.startswith(f'touch: {expected}'), reason
    assert 'last frame complete at stamp 1700000000.' in reason
    assert 'camera' not in reason
    named = [s for s in ('/snakes/finger1', '/snakes/block', '/contacts') if s in reason]
    assert named == [f'/snakes/{q}' if q in OBJECTS else '/contacts' for q in quiet]


def _oversize(points: int = 10_000) -> bytearray:
    """A serialized polygon of ``points`` points: built once, restamped and published raw
    many times (building 10 000 Point32 takes longer than a frame)."""
    msg = PolygonStamped()
    t = np.linspace(0.0, 2 * np.pi, points, endpoint=False)
    msg.polygon.points = [Point32(x=float(310 + 30 * np.cos(a)), y=float(230 + 30 * np.sin(a)))
                          for a in t]
    return bytearray(serialize_message(msg))


def _restamped(data: bytearray, stamp_ns: int) -> bytes:
    """``data`` with header.stamp set (little-endian CDR: sec, nanosec after 4 bytes)."""
    struct.pack_into('<iI', data, 4, *ns_to_sec_nanosec(stamp_ns))
    return bytes(data)


@pytest.mark.integration
def test_oversize_polygons_are_dropped_counted_and_warned_once(node_processes, ros_graph,
                                                               world_kit):
    """B3: a flood of 10 000-point polygons; the frames still each get their command."""
    statuses = ros_graph.record(DiagnosticArray, 'supervisor/status')
    commands = ros_graph.record(JointState, 'fma/command')
    phases = ros_graph.record(String, 'supervisor/phase', PHASE_QOS)
    inputs = Inputs(ros_graph)
    process = node_processes.start('grasp_supervisor', 'supervisor',
                                   parameters={'tasks': ['touch'], 'status_rate_hz': 20.0})
    process.wait_for_output('supervisor ready', timeout=20.0)
    inputs.wait_for()
    started = ros_graph.call(Trigger, 'supervisor/start', Trigger.Request(), timeout=10.0)
    assert started.success
    phases.wait_for(1, predicate=lambda m: m.data == 'touch')
    world = world_kit.touch_world()
    template = _oversize()
    assert template[1] == 1  # little-endian CDR, as _restamped writes
    published = []
    flood_started = time.monotonic()
    for _ in range(60):  # 2 s at 30 Hz; after each frame's snake, ten oversize polygons with
        obs = world.observe()  # its very stamp: the burst must not push the snake out
        flood = _restamped(template, obs.stamp_ns)
        inputs.frame(obs, send=('finger1',))
        for _ in range(10):
            inputs.snakes['finger1'].publish(flood)
        inputs.frame(obs, send=('block', 'contacts'))
        published.append(obs.stamp_ns)
        time.sleep(1 / 30)
    flood_s = time.monotonic() - flood_started
    statuses.wait_for(1, timeout=10.0, predicate=lambda m: any(
        kv.key == 'oversize_polygons_dropped' and int(kv.value) >= 500
        for kv in m.status[0].values))
    commands.wait_for(1, timeout=10.0,
                      predicate=lambda m: stamp_to_ns(m.header.stamp) == published[-1])
    commanded = {stamp_to_ns(m.header.stamp) for m in commands.messages}
    assert len(commanded & set(published)) >= 0.9 * len(published)  # one command a frame
    out = process.output()
    # one warning per 5 s: once, unless a loaded machine stretched the 2 s flood
    warnings = out.count('dropping oversize polygons on /snakes/finger1')
    assert 1 <= warnings <= 1 + int(flood_s / 5.0), (warnings, flood_s)
    assert '10000 points, more than max_polygon_points 2000' in out
    assert 'the first; at most one warning per 5 s' in out
    assert process.running() and 'Traceback' not in out
