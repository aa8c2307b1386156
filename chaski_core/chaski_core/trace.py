"""Execution traces (chaski-trace/1): reading them, checking them against the plan's semantics
directly, and replaying them through the compiled dispatcher.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .dispatch import TIME_EPS, CandidateTable, Dispatcher, Output
from .errors import TraceError
from .plan import Plan

__all__ = ["TRACE_FORMAT", "Trace", "load_trace", "parse_trace", "trace_to_dict", "check_trace", "ReplayResult", "replay"]

TRACE_FORMAT = "chaski-trace/1"


@dataclass(frozen=True)
class Trace:
    """What an execution produced: when and by whom each event ran, and who did each activity."""

    plan: str
    events: Mapping[str, tuple[float, str]]
    assignments: Mapping[str, str]


def trace_to_dict(trace: Trace, **extra: Any) -> dict[str, Any]:
    """The chaski-trace/1 document (extra keys, such as run statistics, are added after)."""
    return {
        "format": TRACE_FORMAT,
        "plan": trace.plan,
        "events": {e: {"time": t, "agent": a} for e, (t, a) in sorted(trace.events.items(), key=lambda kv: (kv[1][0], kv[0]))},
        "assignments": dict(trace.assignments),
        **extra,
    }


def parse_trace(data: object, source: str = "<trace>") -> Trace:
    """Validate a parsed chaski-trace/1 document."""
    if not isinstance(data, Mapping):
        raise TraceError(f"{source}: a trace must be a JSON object")
    if data.get("format") != TRACE_FORMAT:
        raise TraceError(f"{source}: format must be {TRACE_FORMAT!r}, got {data.get('format')!r}")
    plan = data.get("plan")
    events = data.get("events")
    assignments = data.get("assignments", {})
    if not isinstance(plan, str):
        raise TraceError(f"{source}: 'plan' must be the plan's name")
    if not isinstance(events, Mapping):
        raise TraceError(f"{source}: 'events' must map event names to {{time, agent}}")
    if not isinstance(assignments, Mapping) or not all(isinstance(k, str) and isinstance(v, str) for k, v in assignments.items()):
        raise TraceError(f"{source}: 'assignments' must map activity ids to agent names")
    out: dict[str, tuple[float, str]] = {}
    for name, rec in events.items():
        if not isinstance(rec, Mapping):
            raise TraceError(f"{source}: events.{name} must be {{time, agent}}")
        t, a = rec.get("time"), rec.get("agent")
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not math.isfinite(t):
            raise TraceError(f"{source}: events.{name}.time must be a finite number, got {t!r}")
        if not isinstance(a, str):
            raise TraceError(f"{source}: events.{name}.agent must be an agent name, got {a!r}")
        out[str(name)] = (float(t), a)
    return Trace(plan, out, dict(assignments))


def load_trace(path: str | Path) -> Trace:
    """Read a chaski-trace/1 JSON file."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TraceError(f"{path}: cannot read a trace: {exc}") from None
    return parse_trace(data, str(path))


def check_trace(plan: Plan, trace: Trace, tol: float = TIME_EPS) -> list[str]:
    """Every way ``trace`` breaks the plan's semantics (empty: a valid execution)."""
    bad: list[str] = []
    if trace.plan != plan.name:
        bad.append(f"the trace is of plan {trace.plan!r}, not {plan.name!r}")
    declared = set(plan.events)
    for e in trace.events:
        if e not in declared:
            bad.append(f"event {e!r} is not in the plan")
    for e in plan.events:
        if e not in trace.events:
            bad.append(f"event {e!r} was never executed")
    times = {e: t for e, (t, _) in trace.events.items()}
    if plan.epoch in times and abs(times[plan.epoch]) > tol:
        bad.append(f"the epoch {plan.epoch} must execute at time 0, not {times[plan.epoch]:g}")
    t0 = times.get(plan.epoch, 0.0)
    for e, (t, a) in trace.events.items():
        if e in declared and t < t0 - tol:
            bad.append(f"event {e} at {t:g} is before the epoch ({t0:g})")
        if a not in plan.agents:
            bad.append(f"event {e} executed by {a!r}, who is not one of the plan's agents")
    work: dict[str, list[tuple[float, float, str]]] = {}
    for act in plan.activities:
        agent = trace.assignments.get(act.id)
        for ev in (act.start, act.end):
            if ev in trace.events and agent is not None and trace.events[ev][1] != agent:
                bad.append(f"{ev} executed by {trace.events[ev][1]}, but {act.id} is assigned to {agent}")
        if agent is None:
            starter = trace.events.get(act.start)
            if starter is None:
                continue
            bad.append(f"activity {act.id} has no agent in the trace's assignments")
            agent = starter[1]
        if agent not in act.options:
            bad.append(f"activity {act.id} done by {agent}, who has no option for it (options: {', '.join(act.options)})")
            continue
        if act.start in times and act.end in times:
            lo, hi = act.options[agent]
            dur = times[act.end] - times[act.start]
            if not lo - tol <= dur <= hi + tol:
                bad.append(f"{act.id} by {agent} lasted {dur:g}, outside [{lo:g}, {hi:g}]")
            work.setdefault(agent, []).append((times[act.start], times[act.end], act.id))
    for c in plan.constraints:
        if c.source in times and c.target in times:
            gap = times[c.target] - times[c.source]
            if not c.lo - tol <= gap <= c.hi + tol:
                bad.append(f"{c.describe()} broken: {c.target} - {c.source} = {gap:g}")
    for agent, spans in work.items():
        spans.sort()
        for i, (s1, e1, x) in enumerate(spans):
            for s2, e2, y in spans[i + 1 :]:
                if not (e1 <= s2 + tol or e2 <= s1 + tol):
                    bad.append(f"{agent} overlaps {x} [{s1:g}, {e1:g}] and {y} [{s2:g}, {e2:g}]")
    return bad


@dataclass(frozen=True)
class ReplayResult:
    """Whether the dispatchers would have allowed every execution of a trace, and if not, the first refused."""

    accepted: bool
    event: str | None = None
    reason: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {"accepted": True} if self.accepted else {"accepted": False, "event": self.event, "reason": self.reason}


def replay(table: CandidateTable, trace: Trace) -> ReplayResult:
    """Feed the trace's executions in time order to a dispatcher and say whether each was allowed.

    Events at equal times are applied in whatever order the candidates' precedences allow, and
    events a candidate forces to one instant are applied together.
    """
    plan = table.plan
    for e, (_, a) in trace.events.items():
        if e not in table.index:
            return ReplayResult(False, e, f"event {e!r} is not in the plan")
        if a not in table.rank:
            return ReplayResult(False, e, f"agent {a!r} is not one of the plan's agents")
    d = Dispatcher(table, plan.agents[0])
    order = sorted(trace.events.items(), key=lambda kv: kv[1][0])
    i = 0
    while i < len(order):
        t0 = order[i][1][0]
        j = i
        while j < len(order) and order[j][1][0] <= t0 + TIME_EPS:
            j += 1
        bucket = {table.index[e]: table.rank[a] for e, (_, a) in order[i:j]}
        refused = _apply_bucket(d, bucket, t0)
        if refused is not None:
            return refused
        i = j
    missing = [e for e in plan.events if e not in trace.events]
    if missing:
        return ReplayResult(
            False, missing[0], f"the trace ends with {len(missing)} events never executed ({', '.join(missing[:5])})"
        )
    return ReplayResult(True)


def _apply_bucket(d: Dispatcher, bucket: dict[int, int], t0: float) -> ReplayResult | None:
    """Apply every execution at time ``t0`` as one batch; explain the first one no candidate allows."""
    t = d.table
    d.state._kill_overdue(t0)
    if d.failure is not None:
        x = next(iter(bucket))
        return ReplayResult(False, t.events[x], f"at {t0:g}: {d.failure}")
    events, perfs = list(bucket), list(bucket.values())
    mask = d.batch_mask(events, perfs, t0)
    if mask.any():
        d.claims._execute(events, perfs, t0, mask, Output())
        return None
    for x, p in bucket.items():
        alone = d.alive & d.performer_ok(x, p) & d.enabled(x, events)
        lb, ub = d.window(x)
        if not (alone & (lb <= t0 + TIME_EPS) & (t0 <= ub + TIME_EPS)).any():
            return ReplayResult(False, t.events[x], _why(d, x, p, t0, events))
    names = ", ".join(t.events[x] for x in events)
    return ReplayResult(False, t.events[events[0]], f"{names} cannot all happen at {t0:g} in any remaining candidate")


def _why(d: Dispatcher, x: int, p: int, t0: float, bucket: list[int]) -> str:
    """Explain, in the plan's words, why no remaining candidate allows ``x`` at ``t0`` by agent ``p``."""
    t = d.table
    name, agent = t.events[x], t.agents[p]
    alive = d.alive
    by_agent = alive & d.performer_ok(x, p)
    if not by_agent.any():
        act = t.activities[int(t.act_of_event[x])]
        who = sorted({t.agents[int(r)] for r in t.perf_k[int(t.act_of_event[x])][alive]})
        return f"{name} executed by {agent}, but every remaining candidate has {act} done by {', '.join(who)}"
    en = by_agent & d.enabled(x, bucket)
    if not en.any():
        k = int(np.flatnonzero(by_agent)[0])
        waits = [t.events[int(y)] for y in t.s_pred[x] if not d.executed[y]]
        waits += [t.events[y] for y in t.waits_in(x, k) if not d.executed[y]]
        if t.is_start[x] and t.prev[int(t.act_of_event[x]), k] >= 0:
            prev = int(t.prev[int(t.act_of_event[x]), k])
            if not d.executed[t.end_ev[prev]]:
                end = t.events[int(t.end_ev[prev])]
                waits = [w for w in waits if w != end] + [f"{end} ({agent} must finish {t.activities[prev]} first)"]
        return f"{name} at {t0:g} came before what it must wait for: {', '.join(dict.fromkeys(waits)) or 'an earlier event'}"
    lb, ub = d.window(x)
    lo, hi = float(lb[en].min()), float(ub[en].max())
    if not ((lb[en] <= t0 + TIME_EPS) & (t0 <= ub[en] + TIME_EPS)).any():
        return f"{name} at {t0:g} is outside every remaining candidate's window (their union spans [{lo:g}, {hi:g}])"
    return f"{name} at {t0:g} must be simultaneous with events that did not happen at that time"
