"""What an agent reports about itself: its ``AgentStatus`` (at 1 Hz and on every change), the bad
input it dropped (counted per kind, logged once per kind), and its history as chaski-trace/1."""

from __future__ import annotations

import json
import math
import time as _wall
from pathlib import Path
from typing import Any

from chaski_core.dispatch import CandidateTable, Dispatcher
from chaski_core.dispatch.grow import GrowingDispatcher
from chaski_core.trace import Trace, trace_to_dict
from chaski_msgs_py.msg import AgentStatus

from .convert import DROP_KINDS, PROTOCOL_VERSION, time_msg

__all__ = ["status_msg", "Drops", "Silences", "write_trace"]


def status_msg(
    *,
    agent: str,
    table: CandidateTable | None,
    disp: Dispatcher | GrowingDispatcher | None,
    state: str,
    ready_ns: int,
    epoch_ns: int,
    plan_time: float,
    executed: int,
    counts: dict[str, int],
    last_error: str,
) -> AgentStatus:
    """The status message; ``plan_time`` is NaN before the epoch is fixed."""
    s = AgentStatus()
    s.protocol_version = PROTOCOL_VERSION
    s.plan_hash = table.plan_hash if table else ""
    s.sender = agent
    s.state = state
    s.ready_stamp = time_msg(ready_ns)
    s.epoch = time_msg(epoch_ns)
    s.time = plan_time
    if disp is not None:
        s.candidates_alive = int(disp.alive.sum())
        s.events_executed = executed
        s.duplicates = disp.stats.duplicates
        s.late_claims = disp.stats.late_claims
        s.divergences = disp.stats.divergences
    s.events_total = table.n if table else 0
    for kind in DROP_KINDS:
        setattr(s, f"dropped_{kind}", counts[kind])
    s.last_error = last_error
    return s


class Drops:
    """Bad input dropped before the dispatcher."""

    def __init__(self, logger: Any) -> None:
        self.logger = logger
        self.counts = dict.fromkeys(DROP_KINDS, 0)
        self.logged: set[str] = set()
        self.status_after = -math.inf

    def drop(self, kind: str, detail: str) -> bool:
        """Count one drop of ``kind``; True if a status should go out now."""
        self.counts[kind] += 1
        if kind not in self.logged:
            self.logged.add(kind)
            self.logger.warning(f"dropping {kind} input (logged once per kind, counted in status): {detail}")
        # a flood of bad input must not become a flood of status: at most 5 a second for drops
        if _wall.monotonic() - self.status_after > 0.2:
            self.status_after = _wall.monotonic()
            return True
        return False


class Silences:
    """The longest wall-clock silence of each peer, as this agent's subscriptions heard it, and the
    same silence in plan time (the heartbeat's and the loss timeout's unit, whatever the rate)."""

    def __init__(self) -> None:
        self.last: dict[str, tuple[float, float]] = {}
        self.longest: dict[str, float] = {}

    def heard(self, sender: str, wall: float, plan: float) -> tuple[float, float]:
        """``sender`` was heard at ``wall`` (plan time ``plan``); the silence it ends, wall and plan
        (0 for the first word)."""
        last_wall, last_plan = self.last.get(sender, (wall, plan))
        self.last[sender] = (wall, plan)
        gap = wall - last_wall
        self.longest[sender] = max(self.longest.get(sender, 0.0), gap)
        return gap, plan - last_plan


def write_trace(
    path: str,
    table: CandidateTable,
    history: dict[str, tuple[float, str]],
    *,
    agent: str,
    observer: bool,
    completed: bool,
    reason: str | None,
    epoch_ns: int,
    **extra: Any,
) -> None:
    """Write the history as chaski-trace/1 (atomically: a reader never sees half a file)."""
    assignments = {a.id: history[a.start][1] for a in table.plan.activities if a.start in history}
    doc = trace_to_dict(
        Trace(table.plan.name, history, assignments),
        agent=agent,
        role="observer" if observer else "dispatcher",
        completed=completed,
        reason=reason,
        epoch_ros_time=epoch_ns * 1e-9,
        **extra,
    )
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(path + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)
