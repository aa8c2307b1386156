"""Conversion between ``chaski_core.protocol`` (the one definition of the protocol) and the typed
ROS 2 messages of ``chaski_msgs_py``, both ways; and between ROS time stamps and nanoseconds.

``to_ros`` stamps every message with ``PROTOCOL_VERSION``; ``from_ros`` returns the protocol
message or raises ``BadMessage`` naming its kind (the node counts and drops those). Checks that
need the plan (hash, senders, events) are in ``classify``.
"""

from __future__ import annotations

import math
from typing import Any

from builtin_interfaces.msg import Time as TimeMsg

from chaski_core import protocol as p
from chaski_core.errors import ChaskiError
from chaski_msgs_py import msg as m

__all__ = [
    "PROTOCOL_VERSION",
    "BadMessage",
    "DROP_KINDS",
    "to_ros",
    "from_ros",
    "classify",
    "ROS_TYPES",
    "time_msg",
    "msg_ns",
]

#: Bumped on any change of the message definitions' meaning.
PROTOCOL_VERSION = 1

#: The kinds of dropped input the node counts (AgentStatus fields ``dropped_<kind>``).
DROP_KINDS = ("malformed", "foreign_hash", "unknown_sender", "bad_time", "unknown_event")

#: protocol class -> ROS message class
ROS_TYPES: dict[type[Any], type[Any]] = {
    p.Claim: m.Claim,
    p.Execution: m.Execution,
    p.Ready: m.Ready,
    p.Heartbeat: m.Heartbeat,
    p.LossClaim: m.LossClaim,
}


class BadMessage(ChaskiError):
    """An incoming message that must be dropped; ``kind`` is one of ``DROP_KINDS``."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail


def to_ros(msg: p.Message) -> Any:
    """The typed ROS message for a protocol message."""
    out = ROS_TYPES[type(msg)]()
    out.protocol_version = PROTOCOL_VERSION
    out.plan_hash = msg.plan
    out.sender = msg.sender
    out.time = float(msg.time)
    if isinstance(msg, p.Claim):
        out.seq = msg.seq
        out.events = list(msg.events)
        out.performers = list(msg.performers)
        out.score = msg.score
    elif isinstance(msg, p.Execution):
        out.event = msg.event
        out.agent = msg.agent
    elif isinstance(msg, p.Ready):
        out.event = msg.event
    elif isinstance(msg, p.LossClaim):
        out.seq = msg.seq
        out.lost = msg.lost
    return out


def from_ros(ros: Any) -> p.Message:
    """The protocol message for a typed ROS message; ``BadMessage`` if it is not one this version reads."""
    if ros.protocol_version != PROTOCOL_VERSION:
        raise BadMessage("malformed", f"protocol version {ros.protocol_version}, this node speaks {PROTOCOL_VERSION}")
    if not math.isfinite(ros.time):
        raise BadMessage("bad_time", f"time {ros.time!r} from {ros.sender!r}")
    if isinstance(ros, m.Claim):
        if not ros.events or len(ros.events) != len(ros.performers):
            raise BadMessage(
                "malformed", f"claim from {ros.sender!r} with {len(ros.events)} events, {len(ros.performers)} performers"
            )
        return p.Claim(ros.sender, ros.plan_hash, ros.seq, ros.time, tuple(ros.events), tuple(ros.performers), ros.score)
    if isinstance(ros, m.Execution):
        return p.Execution(ros.sender, ros.plan_hash, ros.event, ros.time, ros.agent)
    if isinstance(ros, m.Ready):
        return p.Ready(ros.sender, ros.plan_hash, ros.event, ros.time)
    if isinstance(ros, m.Heartbeat):
        return p.Heartbeat(ros.sender, ros.plan_hash, ros.time)
    if isinstance(ros, m.LossClaim):
        return p.LossClaim(ros.sender, ros.plan_hash, ros.seq, ros.time, ros.lost)
    raise BadMessage("malformed", f"not a protocol message: {type(ros).__name__}")


def classify(msg: p.Message, plan_hash: str, agents: frozenset[str], events: frozenset[str]) -> str | None:
    """The drop kind of a converted message against the plan, or None if the dispatcher should see it."""
    if msg.plan != plan_hash:
        return "foreign_hash"
    if msg.sender not in agents:
        return "unknown_sender"
    named: tuple[str, ...] = ()
    who: tuple[str, ...] = ()
    if isinstance(msg, p.Claim):
        named, who = msg.events, msg.performers
    elif isinstance(msg, p.Execution):
        named, who = (msg.event,), (msg.agent,)
    elif isinstance(msg, p.Ready):
        named = (msg.event,)
    elif isinstance(msg, p.LossClaim):
        who = (msg.lost,)
    if any(e not in events for e in named):
        return "unknown_event"
    if any(a not in agents for a in who):
        return "unknown_sender"
    return None


def time_msg(ns: int) -> TimeMsg:
    """A ROS time stamp for ``ns`` nanoseconds."""
    return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def msg_ns(t: TimeMsg) -> int:
    """Nanoseconds of a ROS time stamp."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)
