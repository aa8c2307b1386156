"""The team's topics as one agent sees them: a publisher and a subscription per peer topic (QoS from
``qos``, relative names from ``topics``), the status topic, the matching check, and the relay.

Each agent relays every execution it applies (its own or not) once on the executions topic, so the
kept (transient-local) history of any live agent is the whole history; each executed event gets one
log line. Claims are stamped with the wall clock when sent and received, for the delivery benchmark
(one machine, one clock).
"""

from __future__ import annotations

import functools
import time as _wall
from collections.abc import Callable
from typing import Any

from rclpy.node import Node

from chaski_core import protocol as p
from chaski_msgs_py.msg import AgentStatus, Claim, Execution, Heartbeat, LossClaim, Ready

from . import qos, topics
from .convert import to_ros

__all__ = ["PeerTopics", "Relay", "SLOW_PUBLISH"]

#: A publish call longer than this (wall seconds) is logged: a publish should never block.
SLOW_PUBLISH = 0.1

_ROS_TYPE = {
    topics.CLAIMS: Claim,
    topics.EXECUTIONS: Execution,
    topics.READY: Ready,
    topics.HEARTBEATS: Heartbeat,
    topics.LOSS_CLAIMS: LossClaim,
}
_TOPIC_OF: dict[type[Any], str] = {
    p.Claim: topics.CLAIMS,
    p.Execution: topics.EXECUTIONS,
    p.Ready: topics.READY,
    p.Heartbeat: topics.HEARTBEATS,
    p.LossClaim: topics.LOSS_CLAIMS,
}


class PeerTopics:
    """One agent's publishers and subscriptions on the team's topics."""

    def __init__(self, node: Node, n_events: int, on_peer: Callable[[str, Any], None], on_status: Callable[[Any], None]) -> None:
        """``on_peer(topic, ros_msg)`` and ``on_status(ros_msg)`` get every message heard, echoes included."""
        self.node = node
        self.pubs: dict[str, Any] = {}
        self.subs: list[Any] = []
        for name, ros_type in _ROS_TYPE.items():
            prof = qos.for_topic(name, n_events)
            self.pubs[name] = node.create_publisher(ros_type, name, prof)
            self.subs.append(node.create_subscription(ros_type, name, functools.partial(on_peer, name), prof))
        self.status_pub = node.create_publisher(AgentStatus, topics.STATUS, qos.status())
        self.subs.append(node.create_subscription(AgentStatus, topics.STATUS, on_status, qos.status()))
        self.claim_wall: dict[str, dict[str, float]] = {"sent": {}, "received": {}}
        self.publish_stats: dict[str, float] = {"slow": 0, "max_wall_s": 0.0}

    def publish(self, msg: p.Message) -> None:
        topic = _TOPIC_OF[type(msg)]
        w0 = _wall.perf_counter()
        self.pubs[topic].publish(to_ros(msg))
        took = _wall.perf_counter() - w0
        self.publish_stats["max_wall_s"] = max(self.publish_stats["max_wall_s"], took)
        if took > SLOW_PUBLISH:
            self.publish_stats["slow"] += 1
            self.node.get_logger().warning(f"publishing on {topic} took {took * 1e3:.0f} ms wall")
        if isinstance(msg, p.Claim):
            self.claim_wall["sent"][str(msg.seq)] = _wall.time()

    def heard_claim(self, msg: p.Claim) -> None:
        self.claim_wall["received"].setdefault(f"{msg.sender}:{msg.seq}", _wall.time())

    def publish_status(self, status: AgentStatus) -> None:
        self.status_pub.publish(status)

    def matched(self, peers: int) -> bool:
        """Every peer topic is matched by ``peers`` peers (and this agent's own subscription)."""
        return all(pub.get_subscription_count() >= peers + 1 for pub in self.pubs.values())

    def destroy(self) -> None:
        for s in self.subs:
            self.node.destroy_subscription(s)
        for pub in [*self.pubs.values(), self.status_pub]:
            self.node.destroy_publisher(pub)
        self.subs, self.pubs = [], {}


class Relay:
    """Which executed events were logged, and which went out on the executions topic."""

    def __init__(self) -> None:
        self.published: set[str] = set()
        self.logged: set[str] = set()

    def sent(self, msg: p.Message) -> None:
        """The dispatcher's own message went out (an execution then needs no relay)."""
        if isinstance(msg, p.Execution):
            self.published.add(msg.event)

    def known(self, events: set[str]) -> None:
        """Recovered events: logged and relayed by others already."""
        self.logged |= events
        self.published |= events

    def new(self, history: dict[str, tuple[float, str]]) -> list[tuple[float, str]]:
        """Events of ``history`` not logged yet, in time order (now marked logged)."""
        fresh = sorted((v[0], e) for e, v in history.items() if e not in self.logged)
        self.logged.update(e for _, e in fresh)
        return fresh

    def first(self, event: str) -> bool:
        """True once per event not yet sent: it is to be relayed now."""
        if event in self.published:
            return False
        self.published.add(event)
        return True
