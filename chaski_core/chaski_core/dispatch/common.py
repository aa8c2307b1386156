"""What every room of the dispatcher shares: the time tolerance, the array types, the one
configuration value (``DispatchConfig``), the options a policy chooses among (``Option``,
``Policy``, the default ``keep_most_candidates``), what one call returns (``Output``) and the
counters of what came in (``DispatchStats``). It imports none of the rooms."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..errors import ChaskiError
from ..protocol import Command, Message

__all__ = [
    "TIME_EPS",
    "BoolArray",
    "FloatArray",
    "IntArray",
    "Option",
    "Policy",
    "keep_most_candidates",
    "DispatchConfig",
    "Output",
    "DispatchStats",
]

#: Tolerance on times at run time (sums of seconds; well above float noise, far below physics).
TIME_EPS = 1e-6

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Option:
    """A group this agent could claim: its events and performers, the earliest time, and the score."""

    events: tuple[int, ...]
    performers: tuple[str, ...]
    time: float
    score: int


Policy = Callable[[Sequence[Option]], Option | None]


def keep_most_candidates(options: Sequence[Option]) -> Option | None:
    """Default policy: the option that keeps the most candidates alive, then the earliest, then by event."""
    return min(options, key=lambda o: (-o.score, o.time, o.events), default=None)


@dataclass(frozen=True)
class DispatchConfig:
    """What one agent's dispatcher is told once and every part reads: who it is, the settle interval
    D, the heartbeat period and the loss timeout (seconds), the policy, and the share of live
    candidates at which it moves onto their table (``CandidateTable.restrict``; 0: never)."""

    agent: str
    settle: float = 0.05
    heartbeat: float = 0.5
    loss_timeout: float = 2.0
    policy: Policy = keep_most_candidates
    reroot: float = 0.25

    def __post_init__(self) -> None:
        if self.settle < 100 * TIME_EPS or self.heartbeat <= 0 or self.loss_timeout <= self.heartbeat:
            # claims a hair apart must stay distinguishable from claims at the same time
            raise ChaskiError(f"need settle >= {100 * TIME_EPS:g} s, heartbeat > 0 and loss_timeout > heartbeat")


@dataclass
class Output:
    """What one call of the dispatcher produced: messages to broadcast, commands for this agent's
    robot, and when to call ``tick`` next at the latest (``wake_at``; None: no need). A ``wake_at``
    at the call's own time means at once: the call left work, cut into slices (``slices``)."""

    messages: list[Message] = field(default_factory=list)
    commands: list[Command] = field(default_factory=list)
    wake_at: float | None = None


@dataclass
class DispatchStats:
    """Counters of what came in and what was done with it."""

    claims_sent: int = 0
    claims_granted: int = 0
    claims_rejected: int = 0
    late_claims: int = 0
    duplicates: int = 0
    foreign: int = 0
    malformed: int = 0
    divergences: int = 0
    executions_from_peers: int = 0
    confirmations: int = 0  # a peer's Execution of what this agent had already applied from the claim
    reroots: int = 0  # moves onto the table of the live candidates (``CandidateTable.restrict``)
