"""Nodes spun in-process, in a private rclpy context, by a background executor."""

from __future__ import annotations

from collections.abc import Callable
import threading
import time
from typing import Any, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

NodeT = TypeVar('NodeT', bound=Node)


class MessageRecorder:
    """Keeps every message of one subscription, and waits for them."""

    def __init__(self) -> None:
        self.messages: list[Any] = []
        self._condition = threading.Condition()

    def __call__(self, message: Any) -> None:
        with self._condition:
            self.messages.append(message)
            self._condition.notify_all()

    def wait_for(
        self,
        count: int = 1,
        timeout: float = 10.0,
        predicate: Callable[[Any], bool] | None = None,
    ) -> list[Any]:
        """Wait until ``count`` messages (matching ``predicate``) arrived; return them.

        Raises ``TimeoutError`` with what did arrive, so a failing test says why.
        """

        def matching() -> list[Any]:
            if predicate is None:
                return list(self.messages)
            return [m for m in self.messages if predicate(m)]

        deadline = time.monotonic() + timeout
        with self._condition:
            while len(found := matching()) < count:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise TimeoutError(
                        f'wanted {count} matching messages within {timeout} s, '
                        f'got {len(found)} (of {len(self.messages)} received)'
                    )
                self._condition.wait(remaining)
            return found


class RosTestGraph:
    """A private rclpy context with a background executor, torn down by :meth:`close`.

    Tear-down order matters: an executor thread still spinning when the interpreter exits
    aborts the process, so the thread is stopped and joined before nodes are destroyed and
    the context is shut down.
    """

    def __init__(self, domain_id: int | None = None,
                 executor: Callable[..., Executor] = SingleThreadedExecutor) -> None:
        """``executor(context=...)`` makes the executor (a benchmark's listener takes rclpy's
        EventsExecutor, whose dispatch costs less)."""
        self.context = Context()
        init_kwargs = {} if domain_id is None else {'domain_id': domain_id}
        rclpy.init(context=self.context, **init_kwargs)
        self.executor = executor(context=self.context)
        self._nodes: list[Node] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name='ros-test-graph', daemon=True)
        self._thread.start()
        self._helper: Node | None = None

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def add_node(self, factory: Callable[..., NodeT], *args: Any, **kwargs: Any) -> NodeT:
        """Build a node in this graph's context (``factory(*args, context=..., **kwargs)``)."""
        node = factory(*args, context=self.context, **kwargs)
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    @property
    def helper(self) -> Node:
        """A node of the test's own, for publishers and subscriptions."""
        if self._helper is None:
            self._helper = self.add_node(Node, 'grasp_test_helper')
        return self._helper

    def record(
        self, msg_type: type, topic: str, qos: QoSProfile | int = 10
    ) -> MessageRecorder:
        """Subscribe to ``topic`` and keep every message."""
        recorder = MessageRecorder()
        self.helper.create_subscription(msg_type, topic, recorder, qos)
        return recorder

    def publisher(self, msg_type: type, topic: str, qos: QoSProfile | int = 10):
        return self.helper.create_publisher(msg_type, topic, qos)

    def wait_for_subscribers(self, publisher, count: int = 1, timeout: float = 10.0) -> None:
        """Wait until ``publisher`` is matched by ``count`` subscriptions (discovery done)."""
        deadline = time.monotonic() + timeout
        while publisher.get_subscription_count() < count:
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f'{publisher.topic_name}: {publisher.get_subscription_count()} subscribers '
                    f'after {timeout} s, wanted {count}'
                )
            time.sleep(0.02)

    def wait_for_publishers(self, topic: str, count: int = 1, timeout: float = 10.0) -> None:
        """Wait until ``count`` publishers of ``topic`` are known to this graph.

        Before that, what they publish reliably is lost for subscribers they have not
        discovered yet: wait for this before sending the input that makes them publish.
        """
        name = self.helper.resolve_topic_name(topic)
        deadline = time.monotonic() + timeout
        while self.helper.count_publishers(name) < count:
            if time.monotonic() > deadline:
                raise TimeoutError(f'{name}: {self.helper.count_publishers(name)} publishers '
                                   f'after {timeout} s, wanted {count}')
            time.sleep(0.02)

    def call(self, srv_type: type, name: str, request: Any, timeout: float = 10.0) -> Any:
        """Call a service and wait for its response."""
        client = self.helper.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f'service {name} not available after {timeout} s')
            future = client.call_async(request)
            deadline = time.monotonic() + timeout
            while not future.done():
                if time.monotonic() > deadline:
                    raise TimeoutError(f'service {name} did not answer within {timeout} s')
                time.sleep(0.01)
            return future.result()
        finally:
            self.helper.destroy_client(client)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10.0)
        self.executor.shutdown(timeout_sec=5.0)
        for node in reversed(self._nodes):
            node.destroy_node()
        self._nodes.clear()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> RosTestGraph:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
