"""The ``supervisor`` node: a thin ROS shell around :class:`grasp_supervisor.supervisor.Supervisor`.

It turns ``/snakes/<object>``, ``/contacts``, ``/snakes/status``, ``/fma/state`` and
``/diagnostics`` into one :class:`Observation` per camera frame, feeds the phase logic, and
publishes what it decides: ``/fma/command`` and ``/arm/z_command`` stamped with the causing
frame, ``/supervisor/phase`` (latched) and ``/supervisor/status``; it serves
``/supervisor/start`` and ``/supervisor/abort`` and calls the driver's ``/fma/vent``.

Time: every time-out, the keep-alive and the timers run on the node's ROS clock, which
follows ``use_sim_time`` (a paused replay trips nothing). With ``use_sim_time`` and no
``/clock`` yet that clock reads 0: a run started then would see its first ``/clock`` as a
jump of decades and time out at once, so start (and frames, for autostart) wait for it.

In-process vision: a process that runs the tracker beside the supervisor
(``grasp_bringup``'s ``vision_control``) makes it with ``vision_topics=False`` and hands it
each frame's outlines, contacts and status by a call (:meth:`SupervisorNode.take_vision`):
the same checks, no DDS hop, no messages made and read again, and no wait behind the next
image in the executor. It then subscribes to none of ``/snakes/<object>``, ``/contacts`` and
``/snakes/status``.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import partial
import math
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PolygonStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from grasp_common.chambers import CHAMBER_NAMES
from grasp_common.log_throttle import LogThrottle
from grasp_common.polygons import Points, as_polygon
from grasp_common.stamps import NS_PER_S, ns_to_sec_nanosec, stamp_to_ns
from grasp_runtime import qos, run_node
from grasp_runtime.bounded_polygons import BoundedPolygonSubscription
from grasp_runtime.node_parameters import NodeParameters
from grasp_supervisor.frames import CONTACTS, Frame, FrameAssembler
from grasp_supervisor.observation import ERROR, Contact, Health, Observation, parse_pair
from grasp_supervisor.parameters import PARAMETERS, SPECS, build_config, config_errors
from grasp_supervisor.phases import Command, Phase
from grasp_supervisor.supervisor import Supervisor


def ns_to_stamp(ns: int) -> Time:
    sec, nanosec = ns_to_sec_nanosec(ns)
    return Time(sec=sec, nanosec=nanosec)


def status_level(level: Any) -> int:
    """``DiagnosticStatus.level`` is a byte in rclpy (``b'\\x02'``); make it an int."""
    if isinstance(level, (bytes, bytearray)):
        return level[0] if level else 0
    return int(level)



class SupervisorNode(Node):
    def __init__(self, vision_topics: bool = True, **kwargs) -> None:
        """``vision_topics``: subscribe to the snakes, contacts and tracker status (False:
        they come by :meth:`take_vision`)."""
        super().__init__('supervisor', **kwargs)
        self._vision_topics = vision_topics
        self.parameters = NodeParameters(self, PARAMETERS, check=config_errors,
                                         refuse=self._refuse_change, apply=self._apply_parameters)
        self._values = self.parameters.values
        errors = config_errors(self._values)
        for error in errors:
            self.get_logger().error(f'parameter: {error}')
        if errors:
            self.get_logger().error('the supervisor will refuse to start until these are fixed')
        self.logic = Supervisor(build_config(self._values))

        self._statuses: dict[str, Health] = {}
        self._driver_faults: dict[str, str] = {}
        self._pressures: dict[str, float] | None = None
        self._contacts_seen = False
        self._last_stamp_ns: int | None = None
        self._autostarted = False
        self._last_command: JointState | None = None
        self._last_command_time = 0.0
        self._warned: set[str] = set()

        self._command_pub = self.create_publisher(JointState, 'fma/command', 10)
        self._z_pub = self.create_publisher(Float64, 'arm/z_command', 10)
        self._phase_pub = self.create_publisher(String, 'supervisor/phase', qos.LATCHED)
        self._status_pub = self.create_publisher(DiagnosticArray, 'supervisor/status', 10)
        self._vent_client = self.create_client(Trigger, 'fma/vent')

        self._snake_subs: dict[str, BoundedPolygonSubscription] = {}
        self._snake_topics: dict[str, str] = {}  # by object: its resolved topic name
        self._dropped_polygons = LogThrottle(period=5.0)
        self._assembler = FrameAssembler((), ())
        self._contacts_topic = self.resolve_topic_name('contacts')
        if vision_topics:
            self.create_subscription(JointState, 'contacts', self._on_contacts, 10)
            self.create_subscription(DiagnosticArray, 'snakes/status', self._on_snake_status,
                                     10)
        self._wire_objects()
        self.create_subscription(JointState, 'fma/state', self._on_fma_state, 10)
        self.create_subscription(DiagnosticArray, 'diagnostics', self._on_diagnostics, 10)
        self.create_service(Trigger, 'supervisor/start', self._on_start)
        self.create_service(Trigger, 'supervisor/abort', self._on_abort)

        self._tick_timer = None
        self._status_timer = None
        self._make_timers()

        self._phase_pub.publish(String(data=self.logic.phase.value))
        self._publish_status()
        self.get_logger().info(
            f'supervisor ready: tasks {" → ".join(self.logic.config.tasks)}, objects '
            f'{", ".join(self.logic.config.objects())}, autostart {self._values["autostart"]}'
        )

    # ----------------------------------------------------------------- parameters

    def _refuse_change(self, changed: Mapping[str, Any]) -> str | None:
        """What a run that is active must keep: the tasks, fingers, target and chambers."""
        if not self.logic.running:
            return None
        structural = [n for n, v in changed.items()
                      if 'structural' in SPECS[n].tags and v != self._values[n]]
        if not structural:
            return None
        return (f'cannot change {", ".join(structural)} while {self.logic.phase.value} is '
                'running; abort first')

    def _apply_parameters(self, changed: Mapping[str, Any]) -> None:
        self.logic.config = build_config(self._values)
        if any('structural' in SPECS[n].tags for n in changed):
            self._wire_objects()
        if {'tick_rate_hz', 'status_rate_hz'} & changed.keys():
            self._make_timers()

    def _wire_objects(self) -> None:
        """Subscribe to the snakes the configured tasks need (and only to those)."""
        config = self.logic.config
        objects = config.objects()
        for name in [n for n in self._snake_topics if n not in objects]:
            del self._snake_topics[name]
            if name in self._snake_subs:
                self._snake_subs.pop(name).destroy()
        for name in objects:
            if name in self._snake_topics:
                continue
            try:
                if self._vision_topics:
                    subscription = BoundedPolygonSubscription(
                        self, f'snakes/{name}', partial(self._on_snake, name),
                        max_points=lambda: self._values['max_polygon_points'],
                        warnings=self._dropped_polygons, on_drop=partial(self._on_dropped, name))
                    self._snake_subs[name] = subscription
                    self._snake_topics[name] = subscription.topic_name
                else:
                    self._snake_topics[name] = self.resolve_topic_name(f'snakes/{name}')
            except Exception as exc:  # an invalid topic name must not crash the node
                self.get_logger().error(f'cannot subscribe to snakes/{name}: {exc}')
        self._assembler = FrameAssembler(objects, config.pairs())
        self.logic.inputs.expect(
            [self._snake_topics[n] for n in objects if n in self._snake_topics]
            + ([self._contacts_topic] if config.pairs() else []))

    def _make_timers(self) -> None:
        for timer in (self._tick_timer, self._status_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._tick_timer = self.create_timer(1.0 / self._values['tick_rate_hz'], self._on_tick)
        self._status_timer = self.create_timer(
            1.0 / self._values['status_rate_hz'], self._publish_status)

    # ----------------------------------------------------------------- inputs

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds / NS_PER_S

    def _waiting_for_clock(self) -> bool:
        """``use_sim_time`` before the first ``/clock``: ROS time does not run yet."""
        clock = self.get_clock()
        return clock.ros_time_is_active and clock.now().nanoseconds == 0

    def _warn_once(self, key: str, text: str) -> None:
        """Bad input is reported once per kind (then throttled), never raised."""
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)
        else:
            self.get_logger().warning(text, throttle_duration_sec=10.0)

    def _on_dropped(self, name: str, why: str) -> None:
        """An oversize (or unreadable) polygon, dropped unread: the topic did not go quiet."""
        self.logic.inputs.refused(self._snake_topics[name], self._now(), why)

    def take_vision(self, outlines: Mapping[str, Points], contacts: JointState | None,
                    status: DiagnosticArray) -> None:
        """One frame of the tracker in this process: each object's outline ((N, 2) pixels,
        the points its polygon message carries), the contacts (None when not measured) and
        the status, whose header stamps the frame: as the subscriptions would have delivered
        them, without the messages made and read again."""
        self._on_snake_status(status)
        stamp_ns = stamp_to_ns(status.header.stamp)
        for name, outline in outlines.items():
            if name in self._snake_topics:
                self._take_snake(name, stamp_ns, outline)
        if contacts is not None:
            self._on_contacts(contacts)

    def _on_snake(self, name: str, msg: PolygonStamped) -> None:
        self._take_snake(name, stamp_to_ns(msg.header.stamp),
                         [(p.x, p.y) for p in msg.polygon.points])

    def _take_snake(self, name: str, stamp_ns: int,
                    points: Points | list[tuple[float, float]]) -> None:
        topic = self._snake_topics[name]
        try:
            polygon = as_polygon(points)
        except ValueError as exc:
            self.logic.inputs.refused(topic, self._now(), str(exc))
            self._warn_once(f'snake:{name}', f'ignoring snakes/{name}: {exc}')
            return
        self._heard(name, topic, stamp_ns)
        for frame in self._assembler.add_snake(name, stamp_ns, polygon):
            self._on_frame(frame)
        self._warn_if_stuck(name, f'snakes/{name}')

    def _on_contacts(self, msg: JointState) -> None:
        n = len(msg.name)
        if len(msg.position) != n or len(msg.velocity) not in (0, n):
            self._warn_once('contacts', f'ignoring /contacts: {n} names, {len(msg.position)} '
                                        f'positions, {len(msg.velocity)} velocities')
            return
        contacts: dict[frozenset[str], Contact] = {}
        for i, name in enumerate(msg.name):
            key = parse_pair(name)
            distance = msg.position[i]
            rate = msg.velocity[i] if msg.velocity else 0.0
            if key is None or not math.isfinite(distance):
                self._warn_once('contact-entry', f'ignoring /contacts entry {name!r} = {distance}')
                continue
            contacts[key] = Contact(float(distance), float(rate) if math.isfinite(rate) else 0.0)
        self._contacts_seen = True
        stamp_ns = stamp_to_ns(msg.header.stamp)
        self._heard(CONTACTS, self._contacts_topic, stamp_ns)
        for frame in self._assembler.add_contacts(stamp_ns, contacts):
            self._on_frame(frame)
        self._warn_if_stuck(CONTACTS, 'contacts')

    def _heard(self, source: str, topic: str, stamp_ns: int) -> None:
        """Tell the input watch that ``topic`` delivered (before the frame it may complete):
        usable unless its stamp does not advance."""
        newest = self._assembler.newest_stamp(source)
        if newest is not None and stamp_ns <= newest:
            self.logic.inputs.refused(topic, self._now(), f'stamp not newer than {newest} ns')
        else:
            self.logic.inputs.heard(topic, self._now())

    def _warn_if_stuck(self, source: str, topic: str) -> None:
        """A source that repeats (or goes back to) old stamps never makes a frame: say so."""
        run = self._assembler.stale_run(source)
        if run >= self._assembler.stuck_after:
            newest = self._assembler.newest_stamp(source)
            self._warn_once(f'stale:{source}', f'{topic}: stamps are not advancing ({run} '
                                               f'messages in a row not newer than {newest} ns); '
                                               'every frame needs the stamp of its image')

    def _on_fma_state(self, msg: JointState) -> None:
        if len(msg.effort) != len(msg.name):
            self._warn_once('state', f'ignoring /fma/state: {len(msg.name)} names but '
                                     f'{len(msg.effort)} efforts')
            return
        pressures = {n: float(p) for n, p in zip(msg.name, msg.effort, strict=True)
                     if n in CHAMBER_NAMES and math.isfinite(p)}
        if pressures:
            self._pressures = pressures

    def _on_snake_status(self, msg: DiagnosticArray) -> None:
        lost = False
        for status in msg.status:
            name = status.hardware_id or status.name.rsplit('/', 1)[-1]
            level = status_level(status.level)
            self._statuses[name] = Health(level, status.message)
            lost = lost or (level == ERROR and name in self.logic.needed_objects())
        if lost:  # act now, do not wait for a frame that may never come
            self.logic.update_health(self._statuses, self._driver_fault())
            self._apply(self.logic.tick(self._now(), stamp_to_ns(msg.header.stamp)))

    def _is_driver(self, status: DiagnosticStatus) -> bool:
        prefixes = self._values['driver_status_prefixes']
        return (status.hardware_id in self._values['driver_hardware_ids']
                or any(status.name.startswith(p) for p in prefixes if p))

    def _driver_fault(self) -> str | None:
        return '; '.join(sorted(self._driver_faults.values())) or None

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        new_fault = False
        for status in msg.status:
            if not self._is_driver(status):
                continue
            key = f'{status.hardware_id}/{status.name}'
            if status_level(status.level) == ERROR:
                new_fault = new_fault or key not in self._driver_faults
                self._driver_faults[key] = f'{status.name}: {status.message}'
            else:
                self._driver_faults.pop(key, None)
        self.logic.update_health(self._statuses, self._driver_fault())
        if new_fault:
            self._apply(self.logic.tick(self._now(), stamp_to_ns(msg.header.stamp)))

    def _on_frame(self, frame: Frame) -> None:
        self._last_stamp_ns = frame.stamp_ns
        if self._waiting_for_clock():
            self._warn_once('clock', 'ignoring frames: use_sim_time is set and no /clock has '
                                     'arrived yet')
            return
        now = self._now()
        if (self._values['autostart'] and not self._autostarted
                and self.logic.phase is Phase.IDLE and self._inputs_live()):
            self._autostarted = True
            _, message, command = self.logic.start(now, frame.stamp_ns)
            self.get_logger().info(f'autostart: {message}')
            self._apply(command)
        observation = Observation(
            now=now,
            stamp_ns=frame.stamp_ns,
            snakes=frame.snakes,
            contacts=frame.contacts or {},
            statuses=dict(self._statuses),
            pressures=self._pressures,
            driver_fault=self._driver_fault(),
        )
        self._apply(self.logic.step(observation))

    def _inputs_live(self) -> bool:
        """Autostart only when snakes, contacts, pressures and the driver are all there."""
        config = self.logic.config
        lost = any(self._statuses.get(n, Health(0)).level == ERROR for n in config.objects())
        return (self._pressures is not None
                and (self._contacts_seen or not config.pairs())
                and not lost and self._driver_fault() is None)

    # ----------------------------------------------------------------- services and timers

    def _stamp_for_request(self) -> int:
        return self._last_stamp_ns if self._last_stamp_ns is not None else \
            self.get_clock().now().nanoseconds

    def _on_start(self, request: Trigger.Request, response: Trigger.Response):
        if self._waiting_for_clock():
            response.success = False
            response.message = 'use_sim_time is set and no /clock has arrived yet: start refused'
            self.get_logger().warning(response.message)
            return response
        ok, message, command = self.logic.start(self._now(), self._stamp_for_request())
        self._apply(command)
        if not ok:
            self.get_logger().warning(f'start refused: {message}')
        response.success, response.message = ok, message
        return response

    def _on_abort(self, request: Trigger.Request, response: Trigger.Response):
        previous = self.logic.phase.value
        command = self.logic.abort(self._now(), self._stamp_for_request(),
                                   f'abort requested during {previous}')
        self._apply(command)
        response.success, response.message = True, f'aborted during {previous}; vented'
        return response

    def _on_tick(self) -> None:
        now = self._now()
        self.logic.update_health(self._statuses, self._driver_fault())
        self._apply(self.logic.tick(now))
        if (self.logic.commanding and self._last_command is not None
                and now - self._last_command_time > self._values['keepalive_period_s']):
            self._command_pub.publish(self._last_command)  # same stamp: same cause
            self._last_command_time = now

    # ----------------------------------------------------------------- outputs

    def _apply(self, command: Command | None) -> None:
        if command is None:
            return
        for transition in command.transitions:
            self._phase_pub.publish(String(data=transition.phase.value))
            text = f'→ {transition.phase.value} (attempt {command.attempt}): {transition.reason}'
            if transition.phase in (Phase.FAILED, Phase.ABORTED):
                self.get_logger().warning(text)
            else:
                self.get_logger().info(text)
        stamp = ns_to_stamp(command.stamp_ns)
        if command.setpoints is not None:
            msg = JointState(name=list(CHAMBER_NAMES), effort=[float(p) for p in command.setpoints])
            msg.header.stamp = stamp
            self._command_pub.publish(msg)
            self._last_command = msg
            self._last_command_time = self._now()
        if command.z_m is not None:
            self._z_pub.publish(Float64(data=float(command.z_m)))
        if command.vent:
            self._call_vent()
        if command.transitions:
            self._publish_status()

    def _call_vent(self) -> None:
        """Zero set-points went out already; ask the driver to vent too, without waiting."""
        if not self._vent_client.service_is_ready():
            self.get_logger().warning('fma/vent is not available: zero set-points sent only')
            return
        future = self._vent_client.call_async(Trigger.Request())
        future.add_done_callback(self._vent_done)

    def _vent_done(self, future) -> None:
        try:
            result = future.result()
        except Exception as exc:  # a failed call is reported, not raised
            self.get_logger().error(f'fma/vent failed: {exc}')
            return
        if result is not None and not result.success:
            self.get_logger().error(f'fma/vent refused: {result.message}')

    def _publish_status(self) -> None:
        snapshot = self.logic.snapshot()
        level = {Phase.FAILED: DiagnosticStatus.ERROR,
                 Phase.ABORTED: DiagnosticStatus.WARN}.get(self.logic.phase, DiagnosticStatus.OK)
        status = DiagnosticStatus(
            level=level,
            name='supervisor',
            message=f'{self.logic.phase.value}: {self.logic.reason}',
            hardware_id='grasp_supervisor',
            values=[KeyValue(key=k, value=v)
                    for k, v in {**snapshot, **self._input_counts()}.items()],
        )
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._status_pub.publish(array)

    def _input_counts(self) -> dict[str, str]:
        """The node's own counters for /supervisor/status."""
        return {
            'frames_assembled': str(self._assembler.released),
            'late_messages': str(self._assembler.late),
            'oversize_polygons_dropped': str(sum(s.oversize for s in self._snake_subs.values())),
        }

    def destroy_node(self) -> None:
        """Leave nothing inflated: a supervisor that stops commanding vents first."""
        if self.logic.commanding:
            try:
                msg = JointState(name=list(CHAMBER_NAMES), effort=[0.0] * len(CHAMBER_NAMES))
                msg.header.stamp = self.get_clock().now().to_msg()
                self._command_pub.publish(msg)
            except Exception:  # shutting down: the driver's watchdog vents
                pass
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    run_node(SupervisorNode, args)
