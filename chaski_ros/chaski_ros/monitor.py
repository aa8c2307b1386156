"""``chaski monitor``: the live timeline of a running team (who executed what, when; each agent's state
and candidates alive), from the executions and status topics. It stands in for ``ros2 topic echo``
and is what ``chaski launch`` watches the team with.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from typing import Any, TextIO

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from chaski_msgs_py.msg import AgentStatus, Execution

from . import qos, topics
from .convert import PROTOCOL_VERSION

__all__ = ["TeamWatcher", "main"]

_FINAL = ("done", "failed", "stopped", "observer")


class TeamWatcher(Node):
    """Collects the team's executions (once per event) and each agent's latest status."""

    def __init__(
        self, namespace: str, out: TextIO | None = None, on_execution: Callable[[str, float, str], None] | None = None
    ) -> None:
        super().__init__("monitor", namespace=namespace)
        self.out = out
        self.on_execution = on_execution
        self.executions: dict[str, tuple[float, str]] = {}
        self.status: dict[str, AgentStatus] = {}
        self.plan_hash: str | None = None
        # depth: any plan's events twice over; transient-local, so a late monitor gets the history
        self.create_subscription(Execution, topics.EXECUTIONS, self._on_execution, qos.executions(4096))
        self.create_subscription(AgentStatus, topics.STATUS, self._on_status, qos.status())

    def _say(self, text: str) -> None:
        if self.out is not None:
            print(text, file=self.out, flush=True)

    def _on_execution(self, m: Execution) -> None:
        if m.protocol_version != PROTOCOL_VERSION or not math.isfinite(m.time) or m.event in self.executions:
            return
        if self.plan_hash is not None and m.plan_hash != self.plan_hash:
            return
        self.executions[m.event] = (m.time, m.agent)
        self._say(f"{m.time:10.3f}  {m.agent:>10} executes {m.event}")
        if self.on_execution is not None:
            self.on_execution(m.event, m.time, m.agent)

    def _on_status(self, s: AgentStatus) -> None:
        if s.protocol_version != PROTOCOL_VERSION:
            return
        old = self.status.get(s.sender)
        self.status[s.sender] = s
        if old is None or (old.state, old.candidates_alive, old.last_error) != (s.state, s.candidates_alive, s.last_error):
            t = "" if math.isnan(s.time) else f"{s.time:10.3f}"
            err = f"  ({s.last_error})" if s.last_error else ""
            self._say(
                f"{t:>10}  {s.sender:>10} is {s.state}: {s.candidates_alive} candidates alive, "
                f"{s.events_executed}/{s.events_total} events{err}"
            )

    def all_over(self) -> bool:
        return bool(self.status) and all(s.state in _FINAL for s in self.status.values())

    def timeline(self) -> list[tuple[float, str, str]]:
        return sorted((t, a, e) for e, (t, a) in self.executions.items())


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="chaski monitor", description="print the live timeline of a running Chaski team")
    ap.add_argument("--domain", type=int, help="ROS_DOMAIN_ID of the team (default: the environment's)")
    ap.add_argument("--namespace", default=topics.DEFAULT_NAMESPACE)
    ap.add_argument("--until-done", action="store_true", help="exit once every agent heard is done, failed or stopped")
    ap.add_argument("--duration", type=float, default=math.inf, help="exit after this many seconds (wall)")
    args = ap.parse_args(argv)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init(args=["chaski_monitor"], domain_id=args.domain, signal_handler_options=SignalHandlerOptions.NO)
    import signal
    import time

    stop: list[int] = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    node: Any = None
    try:
        node = TeamWatcher(args.namespace.strip("/"), sys.stdout)
        t0 = time.monotonic()
        while rclpy.ok() and not stop and time.monotonic() - t0 < args.duration:
            rclpy.spin_once(node, timeout_sec=0.1)
            if args.until_done and node.all_over():
                break
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
