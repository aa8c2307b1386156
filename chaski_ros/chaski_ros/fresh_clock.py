"""The latest /clock value, read on a thread of its own so a node busy in a long callback still
knows the sim time when it resumes.

A node's own sim time is the last /clock message its executor has processed: after a dispatcher
call of a second, the callbacks queued behind it would run with a time a second stale (and claim,
or command a robot, a second late). This reader has its own context, node and
SingleThreadedExecutor on a daemon thread; ``now_ns`` is the newest /clock it has received.
"""

from __future__ import annotations

import threading

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from . import qos, topics

__all__ = ["FreshClock"]


class FreshClock:
    def __init__(self, name: str) -> None:
        self.latest = 0
        self.context = Context()
        rclpy.init(context=self.context, args=[])
        self.node = Node(f"{name}_clock_reader", context=self.context, start_parameter_services=False)
        self.node.create_subscription(Clock, topics.CLOCK, self._on_clock, qos.clock())
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, name=f"{name}-clock", daemon=True)
        self.thread.start()

    def _on_clock(self, m: Clock) -> None:
        ns = int(m.clock.sec) * 1_000_000_000 + int(m.clock.nanosec)
        self.latest = max(self.latest, ns)

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.1)
        except (ExternalShutdownException, rclpy.executors.ShutdownException):
            pass
        except Exception:  # the context went away under the thread at shutdown
            if self.context.ok():
                raise

    def now_ns(self) -> int:
        return self.latest

    def close(self) -> None:
        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)
        self.node.destroy_node()
