"""Every topic and action name of a Chaski team, relative to the team's namespace (parameter ``namespace``).

The agents of one plan share one namespace (default ``chaski``); a robot's action and its window
updates live under the agent's name (``left/execute_activity``), as the simulator contract fixes.
"""

from __future__ import annotations

__all__ = [
    "DEFAULT_NAMESPACE",
    "CLAIMS",
    "EXECUTIONS",
    "READY",
    "HEARTBEATS",
    "LOSS_CLAIMS",
    "STATUS",
    "PEER_TOPICS",
    "CLOCK",
    "execute_activity",
    "finish_window",
]

DEFAULT_NAMESPACE = "chaski"

CLAIMS = "claims"
EXECUTIONS = "executions"
READY = "ready"
HEARTBEATS = "heartbeats"
LOSS_CLAIMS = "loss_claims"
STATUS = "status"
#: The topics dispatchers talk on (one per protocol message).
PEER_TOPICS = (CLAIMS, EXECUTIONS, READY, HEARTBEATS, LOSS_CLAIMS)
CLOCK = "/clock"


def execute_activity(agent: str) -> str:
    """The robot action of ``agent``."""
    return f"{agent}/execute_activity"


def finish_window(agent: str) -> str:
    """The topic of window updates for ``agent``'s running goal."""
    return f"{agent}/finish_window"
