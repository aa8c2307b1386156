"""What every room of the dispatcher shares: the time tolerance, the array types, what one call
returns (``Output``) and the counters of what came in (``DispatchStats``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..protocol import Command, Message

__all__ = ["TIME_EPS", "BoolArray", "FloatArray", "IntArray", "Output", "DispatchStats"]

#: Tolerance on times at run time (sums of seconds; well above float noise, far below physics).
TIME_EPS = 1e-6

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass
class Output:
    """What one call of the dispatcher produced."""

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
