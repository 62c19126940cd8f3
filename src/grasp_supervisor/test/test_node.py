"""The supervisor node end to end against scripted publishers (in-process and installed)."""

from __future__ import annotations

from pathlib import Path
import threading
import time

from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Point32, PolygonStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from grasp_common.chambers import CHAMBER_NAMES
from grasp_common.stamps import stamp_to_ns
from grasp_runtime.qos import LATCHED as PHASE_QOS
from grasp_supervisor.supervisor_node import SupervisorNode, ns_to_stamp

CONFIG_DIR = Path(get_package_share_directory('grasp_supervisor')) / 'config'
FAST = {
    'calibration.pulse_pa': 5000.0,
    'calibration.pulse_s': 0.2,
    'calibration.settle_s': 0.2,
}


def overrides(**values) -> list[Parameter]:
    return [Parameter(name.replace('__', '.'), value=value) for name, value in values.items()]


class VentService:
    """The driver's /fma/vent, counting calls."""

    def __init__(self, graph) -> None:
        self.calls = 0
        self._event = threading.Event()
        graph.helper.create_service(Trigger, 'fma/vent', self._serve)

    def _serve(self, request, response):
        self.calls += 1
        self._event.set()
        response.success, response.message = True, 'vented'
        return response

    def wait(self, timeout: float = 5.0) -> bool:
        return self._event.wait(timeout)


class ScriptedInputs:
    """Publishes a synthetic world as the tracker, contact monitor and driver would."""

    def __init__(self, graph, objects, pair_names) -> None:
        self.graph = graph
        self.snakes = {n: graph.publisher(PolygonStamped, f'snakes/{n}') for n in objects}
        self.contacts = graph.publisher(JointState, 'contacts')
        self.status = graph.publisher(DiagnosticArray, 'snakes/status')
        self.state = graph.publisher(JointState, 'fma/state')
        self.diagnostics = graph.publisher(DiagnosticArray, 'diagnostics')
        self.pair_names = pair_names  # e.g. 'block|finger1': the reverse of the config

    def wait_for_supervisor(self) -> None:
        for pub in [*self.snakes.values(), self.contacts, self.status, self.state]:
            self.graph.wait_for_subscribers(pub)

    def publish_status(self, stamp_ns: int, levels: dict[str, bytes]) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = ns_to_stamp(stamp_ns)
        msg.status = [DiagnosticStatus(level=level, name=f'snake_tracker/{n}', hardware_id=n,
                                       message='tracking' if level == DiagnosticStatus.OK
                                       else 'lost')
                      for n, level in levels.items()]
        self.status.publish(msg)

    def vision_messages(self, obs) -> tuple[dict[str, PolygonStamped], JointState,
                                            DiagnosticArray]:
        """What the tracker would publish of ``obs``: polygons, contacts, status."""
        stamp = ns_to_stamp(obs.stamp_ns)
        polygons = {}
        for name, polygon in obs.snakes.items():
            msg = PolygonStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = 'camera_optical_frame'
            msg.polygon.points = [Point32(x=float(x), y=float(y), z=0.0) for x, y in polygon]
            polygons[name] = msg
        contacts = JointState()
        contacts.header.stamp = stamp
        for pair_name in self.pair_names:
            a, b = pair_name.split('|')
            contact = obs.contacts[frozenset((a, b))]
            contacts.name.append(pair_name)
            contacts.position.append(contact.distance_px)
            contacts.velocity.append(contact.rate_px_s)
        status = DiagnosticArray()
        status.header.stamp = stamp
        status.status = [DiagnosticStatus(level=DiagnosticStatus.OK, name=f'snake_tracker/{n}',
                                          hardware_id=n, message='tracking')
                         for n in obs.snakes]
        return polygons, contacts, status

    def publish_state(self, obs) -> None:
        state = JointState(name=list(CHAMBER_NAMES),
                           effort=[obs.pressures[c] for c in CHAMBER_NAMES])
        state.header.stamp = ns_to_stamp(obs.stamp_ns)
        self.state.publish(state)

    def publish(self, obs) -> None:
        polygons, contacts, status = self.vision_messages(obs)
        self.status.publish(status)
        self.publish_state(obs)
        for name, msg in polygons.items():
            self.snakes[name].publish(msg)
        self.contacts.publish(contacts)


def _phases(recorder) -> list[str]:
    return [m.data for m in recorder.messages]


def test_vision_handed_over_in_process_runs_the_loop_without_vision_topics(ros_graph,
                                                                           world_kit):
    """vision_topics=False (vision_control): no subscription to the snakes, contacts or
    tracker status; the frames come by take_vision, on the executor's thread, and the
    closed-loop touch runs as it does on topics."""
    node = ros_graph.add_node(SupervisorNode, vision_topics=False, parameter_overrides=overrides(
        tasks=['calibrate', 'touch'], autostart=True, **FAST))
    VentService(ros_graph)
    inputs = ScriptedInputs(ros_graph, ['finger1', 'block'], ['block|finger1'])
    for topic in ('snakes/finger1', 'snakes/block', 'contacts', 'snakes/status'):
        assert node.count_subscribers(topic) == 0, topic
    ros_graph.wait_for_subscribers(inputs.state)
    commands = ros_graph.record(JointState, 'fma/command')
    world = world_kit.touch_world()
    handed: set[int] = set()
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and node.logic.phase.value != 'done':
        if commands.messages:
            world.setpoints = np.array(commands.messages[-1].effort)
        obs = world.observe()
        inputs.publish_state(obs)
        _, contacts, status = inputs.vision_messages(obs)
        outlines = {name: np.asarray(p, float) for name, p in obs.snakes.items()}
        ros_graph.executor.create_task(
            lambda o=outlines, c=contacts, s=status: node.take_vision(o, c, s))
        handed.add(obs.stamp_ns)
        time.sleep(1.0 / 30.0)
    assert node.logic.phase.value == 'done', node.logic.reason
    assert commands.messages and all(stamp_to_ns(m.header.stamp) in handed
                                     for m in commands.messages)
    assert int(node._input_counts()['frames_assembled']) > 10


def test_closed_loop_touch_autostarts_and_stamps_every_command(ros_graph, world_kit):
    node = ros_graph.add_node(SupervisorNode, parameter_overrides=overrides(
        tasks=['calibrate', 'touch'], autostart=True, **FAST))
    vent = VentService(ros_graph)
    commands = ros_graph.record(JointState, 'fma/command')
    phases = ros_graph.record(String, 'supervisor/phase', PHASE_QOS)
    statuses = ros_graph.record(DiagnosticArray, 'supervisor/status')
    inputs = ScriptedInputs(ros_graph, ['finger1', 'block'], ['block|finger1'])
    inputs.wait_for_supervisor()
    assert phases.wait_for(1)[0].data == 'idle'  # latched: heard although published before
    world = world_kit.touch_world()
    published: set[int] = set()
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and node.logic.phase.value != 'done':
        if commands.messages:
            world.setpoints = np.array(commands.messages[-1].effort)
        obs = world.observe()
        published.add(obs.stamp_ns)
        inputs.publish(obs)
        time.sleep(1.0 / 30.0)
    phases.wait_for(1, predicate=lambda m: m.data == 'done', timeout=5.0)
    assert _phases(phases) == ['idle', 'calibrate', 'touch', 'done']
    assert commands.messages, 'no command was published'
    for msg in commands.messages:
        assert list(msg.name) == list(CHAMBER_NAMES)
        assert stamp_to_ns(msg.header.stamp) in published  # the causing frame's stamp
    efforts = [msg.effort[0] for msg in commands.messages]
    assert max(efforts) > 10000.0  # finger1_a was ramped (calibration found it)
    assert node.logic.choices[('touch', 'finger1')].chambers == ('finger1_a',)
    assert vent.calls == 0  # a touch that succeeds holds, it does not vent
    statuses.wait_for(1, predicate=lambda m: m.status[0].values and any(
        kv.key == 'phase' and kv.value == 'done' for kv in m.status[0].values))


def test_phase_is_latched_and_start_abort_vent(ros_graph):
    ros_graph.add_node(SupervisorNode, parameter_overrides=overrides(tasks=['touch']))
    vent = VentService(ros_graph)
    commands = ros_graph.record(JointState, 'fma/command')
    # a subscriber that joins late still gets the current phase (transient local)
    time.sleep(0.5)
    late = ros_graph.record(String, 'supervisor/phase', PHASE_QOS)
    assert late.wait_for(1, timeout=10.0)[0].data == 'idle'

    started = ros_graph.call(Trigger, 'supervisor/start', Trigger.Request())
    assert started.success and 'started' in started.message
    again = ros_graph.call(Trigger, 'supervisor/start', Trigger.Request())
    assert not again.success and 'already running' in again.message
    late.wait_for(1, predicate=lambda m: m.data == 'touch')

    aborted = ros_graph.call(Trigger, 'supervisor/abort', Trigger.Request())
    assert aborted.success and 'touch' in aborted.message
    late.wait_for(1, predicate=lambda m: m.data == 'aborted')
    assert vent.wait(5.0) and vent.calls == 1
    zero = commands.wait_for(1, predicate=lambda m: not any(m.effort))
    assert list(zero[-1].name) == list(CHAMBER_NAMES)
    # a subscriber joining now sees the phase the supervisor is in: aborted
    latest = ros_graph.record(String, 'supervisor/phase', PHASE_QOS)
    assert latest.wait_for(1, timeout=10.0)[-1].data == 'aborted'


@pytest.mark.parametrize('fault', ['lost-snake', 'driver'])
def test_a_lost_snake_or_driver_fault_vents_at_once(ros_graph, world_kit, fault):
    node = ros_graph.add_node(SupervisorNode, parameter_overrides=overrides(tasks=['touch']))
    vent = VentService(ros_graph)
    commands = ros_graph.record(JointState, 'fma/command')
    phases = ros_graph.record(String, 'supervisor/phase', PHASE_QOS)
    inputs = ScriptedInputs(ros_graph, ['finger1', 'block'], ['finger1|block'])
    inputs.wait_for_supervisor()
    ros_graph.wait_for_subscribers(inputs.diagnostics)
    assert ros_graph.call(Trigger, 'supervisor/start', Trigger.Request()).success
    world = world_kit.touch_world()
    for _ in range(3):
        inputs.publish(world.observe())
        time.sleep(0.03)
    commands.wait_for(1, predicate=lambda m: any(m.effort))
    fault_stamp = world_kit.STAMP0_NS + 999
    if fault == 'lost-snake':
        inputs.publish_status(fault_stamp, {'finger1': DiagnosticStatus.OK,
                                            'block': DiagnosticStatus.ERROR})
        reason = "snake 'block' lost"
    else:
        msg = DiagnosticArray()
        msg.header.stamp = ns_to_stamp(fault_stamp)
        msg.status = [DiagnosticStatus(level=DiagnosticStatus.ERROR, name='driver: link',
                                       hardware_id='fma_valve_board', message='serial lost')]
        inputs.diagnostics.publish(msg)
        reason = 'driver fault: driver: link: serial lost'
    phases.wait_for(1, predicate=lambda m: m.data == 'failed')
    assert reason in node.logic.reason
    assert vent.wait(5.0)
    vented = commands.wait_for(1, predicate=lambda m: not any(m.effort))[-1]
    assert stamp_to_ns(vented.header.stamp) == fault_stamp  # caused by that message


def test_parameters_are_validated_at_run_time(ros_graph):
    node = ros_graph.add_node(SupervisorNode, parameter_overrides=overrides(tasks=['touch']))
    bad = node.set_parameters([Parameter('contact_threshold_px', value=-2.0)])[0]
    assert not bad.successful
    inconsistent = node.set_parameters([Parameter('extract.contact_open_px', value=0.5)])[0]
    assert not inconsistent.successful and 'contact_open_px' in inconsistent.reason
    good = node.set_parameters([Parameter('touch.ramp_pa_per_frame', value=800.0)])[0]
    assert good.successful and node.logic.config.touch.ramp.ramp_pa_per_frame == 800.0
    names = node.set_parameters([Parameter('touch.target', value='bolt')])[0]
    assert names.successful and node.logic.config.objects() == ('finger1', 'bolt')
    assert ros_graph.call(Trigger, 'supervisor/start', Trigger.Request()).success
    refused = node.set_parameters([Parameter('tasks', value=['grasp'])])[0]
    assert not refused.successful and 'while touch is running' in refused.reason
    # thresholds may still change while running
    assert node.set_parameters([Parameter('contact_threshold_px', value=2.0)])[0].successful


@pytest.mark.integration
def test_installed_supervisor_with_the_scenario_files(node_processes, ros_graph):
    vent = VentService(ros_graph)
    phases = ros_graph.record(String, 'supervisor/phase', PHASE_QOS)
    statuses = ros_graph.record(DiagnosticArray, 'supervisor/status')
    z = ros_graph.record(Float64, 'arm/z_command')
    process = node_processes.start(
        'grasp_supervisor', 'supervisor',
        params_files=[CONFIG_DIR / 'supervisor.yaml', CONFIG_DIR / 'grasp_extract.yaml'],
        parameters={'autostart': False, 'contact_threshold_px': 2},  # an int for a float
    )
    process.wait_for_output('supervisor ready', timeout=20.0)
    assert phases.wait_for(1, timeout=20.0)[0].data == 'idle'
    assert 'contact_threshold_px' not in process.output()  # accepted: 2 means 2.0
    started = ros_graph.call(Trigger, 'supervisor/start', Trigger.Request(), timeout=10.0)
    assert started.success and 'calibrate → grasp → extract' in started.message
    phases.wait_for(1, predicate=lambda m: m.data == 'calibrate')
    aborted = ros_graph.call(Trigger, 'supervisor/abort', Trigger.Request(), timeout=10.0)
    assert aborted.success
    phases.wait_for(1, predicate=lambda m: m.data == 'aborted')
    assert vent.wait(10.0)
    final = statuses.wait_for(1, predicate=lambda m: m.status[0].level == DiagnosticStatus.WARN)
    assert 'aborted' in final[-1].status[0].message
    assert not z.messages  # nothing lifted the arm
    assert process.running()
    assert 'Traceback' not in process.output()


def test_malformed_input_is_ignored_without_a_crash(ros_graph, world_kit):
    node = ros_graph.add_node(SupervisorNode, parameter_overrides=overrides(tasks=['touch']))
    inputs = ScriptedInputs(ros_graph, ['finger1', 'block'], ['finger1|block'])
    inputs.wait_for_supervisor()
    ros_graph.wait_for_subscribers(inputs.diagnostics)
    assert ros_graph.call(Trigger, 'supervisor/start', Trigger.Request()).success
    stamp = ns_to_stamp(world_kit.STAMP0_NS)
    two_points = PolygonStamped()
    two_points.header.stamp = stamp
    two_points.polygon.points = [Point32(x=1.0, y=2.0), Point32(x=3.0, y=4.0)]
    inputs.snakes['finger1'].publish(two_points)
    nan_point = PolygonStamped()
    nan_point.header.stamp = stamp
    nan_point.polygon.points = [Point32(x=1.0), Point32(x=float('nan')), Point32(y=3.0)]
    inputs.snakes['block'].publish(nan_point)
    bad_contacts = JointState(name=['finger1|block', 'nonsense'], position=[1.0])
    inputs.contacts.publish(bad_contacts)
    nan_contacts = JointState(name=['finger1|block', 'nonsense'], position=[float('nan'), 2.0])
    inputs.contacts.publish(nan_contacts)
    inputs.state.publish(JointState(name=list(CHAMBER_NAMES), effort=[1.0, 2.0]))
    odd_level = DiagnosticArray(status=[DiagnosticStatus(level=b'\x07', name='driver: x')])
    inputs.diagnostics.publish(odd_level)
    time.sleep(0.5)
    assert node.logic.phase.value == 'touch'
    assert node.logic.degraded_frames == 0  # nothing malformed became a frame
    # and good frames still work afterwards
    world = world_kit.touch_world()
    commands = ros_graph.record(JointState, 'fma/command')
    for _ in range(3):
        inputs.publish(world.observe())
        time.sleep(0.03)
    assert commands.wait_for(1, predicate=lambda m: any(m.effort))


def test_a_bad_start_up_configuration_is_reported_and_can_be_fixed_at_run_time(ros_graph):
    node = ros_graph.add_node(SupervisorNode, parameter_overrides=overrides(
        tasks=['touch'], touch__chambers=['finger2_a'], extract__contact_open_px=0.5))
    refused = ros_graph.call(Trigger, 'supervisor/start', Trigger.Request())
    assert not refused.success and 'invalid configuration' in refused.message
    assert 'touch.chambers' in refused.message and 'contact_open_px' in refused.message
    assert node.set_parameters([Parameter('extract.contact_open_px', value=3.0)])[0].successful
    still = ros_graph.call(Trigger, 'supervisor/start', Trigger.Request())
    assert not still.success and 'contact_open_px' not in still.message
    assert node.set_parameters([Parameter('touch.chambers', value=['finger1_b'])])[0].successful
    assert ros_graph.call(Trigger, 'supervisor/start', Trigger.Request()).success
    assert node.logic.choices[('touch', 'finger1')].chambers == ('finger1_b',)
