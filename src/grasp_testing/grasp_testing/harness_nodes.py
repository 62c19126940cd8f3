"""The harness's own tiny nodes, used to prove the harness (and handy for smoke tests).

``talker`` publishes ``std_msgs/String`` "<text> <n>" at ``rate_hz``; ``echo`` republishes
what it hears on ``input`` to ``output``. ``talker`` with ``ignore_signals:=true`` ignores
SIGINT and SIGTERM, to prove that the harness still stops such a process.
"""

from __future__ import annotations

import signal

from rclpy.node import Node
from std_msgs.msg import String

from grasp_runtime import run_node


class Talker(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('talker', **kwargs)
        self.text = self.declare_parameter('text', 'hello').value
        rate_hz = self.declare_parameter('rate_hz', 20.0).value
        if self.declare_parameter('ignore_signals', False).value:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        self.count = 0
        self.publisher = self.create_publisher(String, 'chatter', 10)
        self.timer = self.create_timer(1.0 / rate_hz, self.publish)

    def publish(self) -> None:
        self.publisher.publish(String(data=f'{self.text} {self.count}'))
        self.count += 1


class Echo(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('echo', **kwargs)
        self.publisher = self.create_publisher(String, 'output', 10)
        self.subscription = self.create_subscription(String, 'input', self.publisher.publish, 10)


def talker_main(args: list[str] | None = None) -> None:
    run_node(Talker, args)


def echo_main(args: list[str] | None = None) -> None:
    run_node(Echo, args)
