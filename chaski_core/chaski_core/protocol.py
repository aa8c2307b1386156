"""What dispatchers say to each other and to their robots: plain, immutable, middleware-free.

The ROS node converts these to and from its typed messages; the in-process simulation passes
them as they are. Every message names the plan's content hash, so agents holding different
plans never act on each other's words.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Claim",
    "Execution",
    "Ready",
    "Heartbeat",
    "LossClaim",
    "Message",
    "StartActivity",
    "FinishWindow",
    "EndActivity",
    "Command",
]


@dataclass(frozen=True)
class Claim:
    """``sender`` proposes to execute ``events`` together at ``time``, each by ``performers[i]``.

    ``score`` is how many candidates the sender counted alive with this choice; it orders
    competing claims for the same instant (the choice that keeps more futures open wins).
    """

    sender: str
    plan: str
    seq: int
    time: float
    events: tuple[str, ...]
    performers: tuple[str, ...]
    score: int = 0


@dataclass(frozen=True)
class Execution:
    """``agent`` executed ``event`` at ``time`` (broadcast by the performer after a granted claim)."""

    sender: str
    plan: str
    event: str
    time: float
    agent: str


@dataclass(frozen=True)
class Ready:
    """The sender's robot has finished the work of the activity ending at ``event``."""

    sender: str
    plan: str
    event: str
    time: float


@dataclass(frozen=True)
class Heartbeat:
    """The sender is alive at ``time``."""

    sender: str
    plan: str
    time: float


@dataclass(frozen=True)
class LossClaim:
    """The sender has not heard from ``lost`` within the timeout: from ``time`` on it is gone."""

    sender: str
    plan: str
    seq: int
    time: float
    lost: str


Message = Claim | Execution | Ready | Heartbeat | LossClaim


@dataclass(frozen=True)
class StartActivity:
    """Robot command: start ``activity`` at ``time``; be done between ``finish_lo`` and ``finish_hi``."""

    activity: str
    time: float
    finish_lo: float
    finish_hi: float


@dataclass(frozen=True)
class FinishWindow:
    """Robot command: the running ``activity`` must now be done between ``lo`` and ``hi``."""

    activity: str
    lo: float
    hi: float


@dataclass(frozen=True)
class EndActivity:
    """Robot command: ``activity`` has ended at ``time`` (its end event executed); the robot is free."""

    activity: str
    time: float


Command = StartActivity | FinishWindow | EndActivity
