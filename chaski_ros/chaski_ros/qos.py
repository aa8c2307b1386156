"""The QoS profiles of every Chaski topic, in one place (publishers and subscribers use the same ones).

- executions: reliable and transient-local, depth at least the plan's events, so a late or
  restarted agent (and ``chaski monitor``) receives the whole history from every live peer;
- status: reliable and transient-local, depth 1, so a joining agent hears each peer's last word
  (join stamp and epoch) however late it comes;
- loss claims: reliable and transient-local, so a restarted agent learns whether it was declared
  lost (it then stays an observer) and which peers were (its state must equal theirs);
- claims, ready, heartbeats and window updates: reliable, volatile (stale ones are of no use: the
  dispatcher drops claims for times already settled).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["executions", "status", "claims", "ready", "heartbeats", "loss_claims", "finish_window", "clock", "for_topic"]


def _reliable(depth: int, latched: bool = False) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def executions(n_events: int) -> QoSProfile:
    """Depth covers every event twice over (an agent relays what it knows, at most once per event)."""
    return _reliable(max(64, 2 * n_events), latched=True)


def status() -> QoSProfile:
    return _reliable(1, latched=True)


def claims() -> QoSProfile:
    return _reliable(256)


def loss_claims() -> QoSProfile:
    return _reliable(64, latched=True)


def ready() -> QoSProfile:
    return _reliable(256)


def heartbeats() -> QoSProfile:
    return _reliable(32)


def finish_window() -> QoSProfile:
    return _reliable(16)


def clock() -> QoSProfile:
    """/clock: rclpy's time source subscribes best effort, depth 1; a newer tick replaces an older one."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def for_topic(topic: str, n_events: int) -> QoSProfile:
    """The profile of a peer topic by its name in ``chaski_ros.topics``."""
    from . import topics

    table = {
        topics.CLAIMS: claims,
        topics.READY: ready,
        topics.HEARTBEATS: heartbeats,
        topics.LOSS_CLAIMS: loss_claims,
    }
    if topic == topics.EXECUTIONS:
        return executions(n_events)
    if topic == topics.STATUS:
        return status()
    return table[topic]()
