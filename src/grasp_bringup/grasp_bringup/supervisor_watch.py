"""The demo's eyes on the graph: the supervisor's phase and status, who subscribes, and
when the valve commands arrive.

A thin rclpy node, spun by the demo's main loop; it keeps what it heard and decides
nothing (the demo does). The latency probe takes the time at which the middleware received
each ``/fma/command`` and ``/contacts`` message (rmw's ``received_timestamp``, taken before
Python sees the message), so the end-to-end latency it gives is that of the loop, not of
whoever is busy in this or the recorder's process.
"""

from __future__ import annotations

from dataclasses import dataclass
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from grasp_common.stamps import stamp_to_ns
from grasp_runtime import qos


@dataclass
class PhaseChange:
    phase: str
    seconds: float  # since the watcher started
    reason: str = ''  # of the transition into this phase, once a status has said it
    confirmed: bool = False  # a status of this phase has arrived (the reason is its own)


class SupervisorWatch(Node):
    """Subscribes ``/supervisor/phase`` (latched) and ``/supervisor/status``."""

    def __init__(self, **kwargs) -> None:
        super().__init__('demo_watch', **kwargs)
        self.started = time.monotonic()
        self.changes: list[PhaseChange] = []
        self.status: dict[str, str] = {}
        self.status_message = ''
        self.create_subscription(String, '/supervisor/phase', self._on_phase, qos.LATCHED)
        self.create_subscription(DiagnosticArray, '/supervisor/status', self._on_status, 10)
        # topic → {header stamp ns: first receipt ns}
        self.received: dict[str, dict[int, int]] = {'/fma/command': {}, '/contacts': {}}
        for topic in self.received:
            self.create_subscription(JointState, topic,
                                     lambda m, info, t=topic: self._on_probe(t, m, info), 10)

    def clock(self) -> float:
        """Seconds since the watcher started (the time base of :attr:`changes`)."""
        return time.monotonic() - self.started

    @property
    def phase(self) -> str | None:
        return self.changes[-1].phase if self.changes else None

    @property
    def reason(self) -> str:
        return self.status.get('reason', '') or self.status_message

    def _on_phase(self, message: String) -> None:
        if self.changes and self.changes[-1].phase == message.data:
            return
        self.changes.append(PhaseChange(message.data, time.monotonic() - self.started))

    def _on_status(self, message: DiagnosticArray) -> None:
        for status in message.status:
            if status.name == 'supervisor':
                self.status = {v.key: v.value for v in status.values}
                self.status_message = status.message
                last = self.changes[-1] if self.changes else None
                if last is not None and self.status.get('phase') == last.phase:
                    last.reason = self.status.get('reason', '') or status.message
                    last.confirmed = True

    def _on_probe(self, topic: str, message: JointState, info) -> None:
        stamp = stamp_to_ns(message.header.stamp)
        received = int(info.get('received_timestamp') or 0) or time.time_ns()
        self.received[topic].setdefault(stamp, received)

    def subscribed(self, topic: str, node_name: str) -> bool:
        """Whether ``node_name`` has a subscription to ``topic`` (graph discovery)."""
        return any(info.node_name == node_name
                   for info in self.get_subscriptions_info_by_topic(topic))

    def published(self, topic: str) -> bool:
        return self.count_publishers(topic) > 0
