"""Brute-force oracle for chaski-plan/1 semantics.

Independent of ``chaski_core`` by design: it takes the parsed plan dict (defaults
not applied), enumerates every task assignment and every synchronization, and
decides each component STN with Floyd-Warshall in exact integer arithmetic.
"""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Iterator, Mapping, Sequence
from fractions import Fraction
from typing import Any

Plan = Mapping[str, Any]
Constraint = tuple[str, str, float, float]
Assignment = dict[str, str]
Orders = dict[str, tuple[str, ...]]

INF = math.inf
# Grid (in seconds) of sampled times: dyadic, so sums of times and of float
# bounds stay exact and every sampled time is exactly representable.
_SAMPLE_GRID = 2**20
# Finite span substituted for an unbounded upper window when sampling.
_OPEN_SPAN = 20


def epoch_of(plan: Plan) -> str:
    """The plan's epoch event (default ``"s"``)."""
    return str(plan.get("epoch", "s"))


def start_of(activity: Mapping[str, Any]) -> str:
    """An activity's start event (default ``"<id>.start"``)."""
    return str(activity.get("start", f"{activity['id']}.start"))


def end_of(activity: Mapping[str, Any]) -> str:
    """An activity's end event (default ``"<id>.end"``)."""
    return str(activity.get("end", f"{activity['id']}.end"))


def bounds_of(constraint: Mapping[str, Any]) -> tuple[float, float]:
    """A plan constraint's ``(min, max)``: missing min is 0, missing max is +inf, None is unbounded."""
    lo = constraint.get("min", 0)
    hi = constraint.get("max", INF)
    return (-INF if lo is None else float(lo), INF if hi is None else float(hi))


def activities_of(plan: Plan) -> list[Mapping[str, Any]]:
    """The plan's activities (an absent key means none)."""
    return list(plan.get("activities") or [])


def agents_of(plan: Plan) -> list[str]:
    """The declared agents, then any agent named only in options (an invalid plan, kept visible)."""
    agents = [str(a) for a in plan.get("agents") or []]
    for act in activities_of(plan):
        agents += [str(a) for a in act["options"] if str(a) not in agents]
    return agents


def events_of(plan: Plan) -> list[str]:
    """All event names: epoch, milestones, then each activity's start and end, without repeats."""
    names = [epoch_of(plan)] + [str(e) for e in plan.get("events") or []]
    for act in activities_of(plan):
        names += [start_of(act), end_of(act)]
    return list(dict.fromkeys(names))


def component_constraints(plan: Plan, assignment: Mapping[str, str], orders: Mapping[str, Sequence[str]]) -> list[Constraint]:
    """Simple constraints ``(from, to, lo, hi)`` of the component STN chosen by ``assignment`` and ``orders``."""
    epoch = epoch_of(plan)
    out: list[Constraint] = []
    for c in plan.get("constraints") or []:
        out.append((str(c["from"]), str(c["to"]), *bounds_of(c)))
    out += [(epoch, e, 0.0, INF) for e in events_of(plan) if e != epoch]
    acts = {str(a["id"]): a for a in activities_of(plan)}
    for aid, agent in assignment.items():
        lo, hi = acts[aid]["options"][agent]
        out.append((start_of(acts[aid]), end_of(acts[aid]), float(lo), float(hi)))
    for order in orders.values():
        for x, y in itertools.pairwise(order):
            out.append((end_of(acts[x]), start_of(acts[y]), 0.0, INF))
    return out


def _scale(constraints: Sequence[Constraint], extra: int = 1) -> int:
    """A power of two turning every finite bound into an integer (every float is dyadic)."""
    den = extra
    for _, _, lo, hi in constraints:
        for v in (lo, hi):
            if math.isfinite(v):
                den = max(den, Fraction(v).denominator)
    return den


def _apsp(events: Sequence[str], constraints: Sequence[Constraint], scale: int) -> list[list[int | None]] | None:
    """Scaled all-pairs shortest paths of the distance graph (None = +inf), or None if inconsistent."""
    idx = {e: i for i, e in enumerate(events)}
    n = len(events)
    d: list[list[int | None]] = [[0 if i == j else None for j in range(n)] for i in range(n)]

    def tighten(i: int, j: int, w: float) -> None:
        if w == INF:
            return
        wi = int(Fraction(w) * scale)
        cur = d[i][j]
        if cur is None or wi < cur:
            d[i][j] = wi

    for a, b, lo, hi in constraints:
        if lo == INF or hi == -INF or math.isnan(lo) or math.isnan(hi):
            return None  # no finite difference satisfies it
        i, j = idx[a], idx[b]  # KeyError on an undeclared event is intended
        tighten(i, j, hi)
        tighten(j, i, -lo)
    for k in range(n):
        dk = d[k]
        for i in range(n):
            dik = d[i][k]
            if dik is None:
                continue
            di = d[i]
            for j in range(n):
                dkj = dk[j]
                if dkj is None:
                    continue
                s = dik + dkj
                dij = di[j]
                if dij is None or s < dij:
                    di[j] = s
    if any((d[i][i] or 0) < 0 for i in range(n)):
        return None
    return d


def consistent(events: Sequence[str], constraints: Sequence[Constraint]) -> bool:
    """Whether the simple temporal network has a solution (exact: no negative cycle)."""
    return _apsp(events, constraints, _scale(constraints)) is not None


def _syncs(plan: Plan, assignment: Mapping[str, str]) -> Iterator[Orders]:
    """Every synchronization of ``assignment``: per agent, every permutation of its activities."""
    agents = agents_of(plan)
    mine = [[str(a["id"]) for a in activities_of(plan) if assignment[str(a["id"])] == ag] for ag in agents]
    for perms in itertools.product(*(itertools.permutations(m) for m in mine)):
        yield dict(zip(agents, perms, strict=True))


def assignments_of(plan: Plan) -> Iterator[Assignment]:
    """Every task assignment, options in the order written."""
    acts = activities_of(plan)
    ids = [str(a["id"]) for a in acts]
    for choice in itertools.product(*([str(ag) for ag in a["options"]] for a in acts)):
        yield dict(zip(ids, choice, strict=True))


def iter_feasible_components(plan: Plan) -> Iterator[tuple[Assignment, Orders]]:
    """Lazily yield the feasible components in the order of :func:`feasible_components`."""
    events = events_of(plan)
    for assignment in assignments_of(plan):
        for orders in _syncs(plan, assignment):
            if consistent(events, component_constraints(plan, assignment, orders)):
                yield assignment, orders


def feasible_components(plan: Plan) -> list[tuple[Assignment, Orders]]:
    """Every ``(assignment, orders)`` whose component STN is consistent, in deterministic order."""
    return list(iter_feasible_components(plan))


def counts(plan: Plan) -> tuple[int, int]:
    """(assignments with at least one feasible synchronization, feasible components)."""
    comps = feasible_components(plan)
    return len({tuple(sorted(a.items())) for a, _ in comps}), len(comps)


def sample_schedule(
    plan: Plan, assignment: Mapping[str, str], orders: Mapping[str, Sequence[str]], rng: random.Random
) -> dict[str, float]:
    """A random solution of the component STN, epoch at 0; raises ValueError if it has none."""
    events = events_of(plan)
    cons = component_constraints(plan, assignment, orders)
    scale = _scale(cons, _SAMPLE_GRID)
    epoch = epoch_of(plan)
    fixed: dict[str, float] = {epoch: 0.0}
    while True:
        d = _apsp(events, cons + [(epoch, e, t, t) for e, t in fixed.items()], scale)
        if d is None:
            raise ValueError("component STN is inconsistent")
        todo = [e for e in events if e not in fixed]
        if not todo:
            return {e: fixed[e] for e in events}
        e = rng.choice(todo)
        i, j = events.index(epoch), events.index(e)
        back, up = d[j][i], d[i][j]
        assert back is not None  # every event is >= epoch, so its lower window is finite
        lo = -back
        hi = lo + _OPEN_SPAN * scale if up is None else up
        # Integers in scaled units, exact as floats while below 2**53.
        fixed[e] = float(Fraction(rng.randint(lo, hi), scale))


def valid_execution(plan: Plan, times: Mapping[str, float], assignment: Mapping[str, str], tol: float = 1e-6) -> list[str]:
    """Every way ``times`` and ``assignment`` break the plan's semantics; empty means a valid execution."""
    bad: list[str] = []
    events = events_of(plan)
    epoch = epoch_of(plan)
    bad += [f"missing event: {e}" for e in events if e not in times]
    bad += [f"extra event: {e}" for e in times if e not in events]
    t = {e: float(v) for e, v in times.items() if e in events}
    bad += [f"not a finite time: {e} = {v}" for e, v in t.items() if not math.isfinite(v)]
    t = {e: v for e, v in t.items() if math.isfinite(v)}

    def diff(a: str, b: str) -> float | None:
        return t[b] - t[a] if a in t and b in t else None

    acts = {str(a["id"]): a for a in activities_of(plan)}
    bad += [f"unknown activity: {a}" for a in assignment if a not in acts]
    by_agent: dict[str, list[str]] = {}
    for aid, act in acts.items():
        agent = assignment.get(aid)
        if agent is None:
            bad.append(f"unassigned activity: {aid}")
            continue
        if agent not in act["options"]:
            bad.append(f"no option: {aid} has no option for agent {agent}")
            continue
        by_agent.setdefault(agent, []).append(aid)
        lo, hi = act["options"][agent]
        dur = diff(start_of(act), end_of(act))
        if dur is not None and not lo - tol <= dur <= hi + tol:
            bad.append(f"duration: {aid} by {agent} lasts {dur} outside [{lo}, {hi}]")
    for k, c in enumerate(plan.get("constraints") or []):
        lo, hi = bounds_of(c)
        v = diff(str(c["from"]), str(c["to"]))
        if v is not None and not lo - tol <= v <= hi + tol:
            bad.append(f"constraint: constraints[{k}] {c['from']}->{c['to']} is {v} outside [{lo}, {hi}]")
    for e in events:
        v = diff(epoch, e)
        if v is not None and v < -tol:
            bad.append(f"before epoch: {e} is {v} before {epoch}")
    for agent, ids in by_agent.items():
        for x, y in itertools.combinations(ids, 2):
            xs, xe, ys, ye = (t.get(f(acts[a])) for a, f in ((x, start_of), (x, end_of), (y, start_of), (y, end_of)))
            if xs is None or xe is None or ys is None or ye is None:
                continue
            if not (xe <= ys + tol or ye <= xs + tol):
                bad.append(f"overlap: {agent} does {x} [{xs}, {xe}] and {y} [{ys}, {ye}] at once")
    return bad


def owner_of(plan: Plan) -> dict[str, str]:
    """Each activity event's activity."""
    return {e: str(a["id"]) for a in activities_of(plan) for e in (start_of(a), end_of(a))}


def hull(
    plan: Plan,
    comps: Sequence[tuple[Mapping[str, str], Mapping[str, Sequence[str]]]],
    hist: Mapping[str, tuple[float, str | None]],
    slack: float = 0.0,
) -> dict[str, tuple[float, float]] | None:
    """Each event's (earliest, latest) time over the components of ``comps`` that agree with
    ``hist`` (executed events pinned to their times, widened by ``slack`` either way, each executed
    activity held to its performer), in exact arithmetic; None if none agrees."""
    events, epoch, owner = events_of(plan), epoch_of(plan), owner_of(plan)
    t0 = hist.get(epoch, (0.0, None))[0]
    pins = [(epoch, e, t - t0 - slack, t - t0 + slack) for e, (t, _) in hist.items() if e != epoch]
    lo = {e: INF for e in events}
    hi = {e: -INF for e in events}
    found = False
    for agents, orders in comps:
        if any(who is not None and e in owner and agents[owner[e]] != who for e, (_, who) in hist.items()):
            continue
        cons = component_constraints(plan, agents, orders) + pins
        scale = _scale(cons, 2**20)
        d = _apsp(events, cons, scale)
        if d is None:
            continue
        found = True
        i = events.index(epoch)
        for j, e in enumerate(events):
            back, up = d[j][i], d[i][j]
            assert back is not None
            lo[e] = min(lo[e], t0 + float(Fraction(-back, scale)))
            hi[e] = max(hi[e], INF if up is None else t0 + float(Fraction(up, scale)))
    return {e: (lo[e], hi[e]) for e in events} if found else None
