"""Hypothesis strategies for small random chaski-plan/1 dicts, shaped as parsed from YAML."""

from __future__ import annotations

import math
from typing import Any

from brute import end_of, events_of, iter_feasible_components
from hypothesis import strategies as st

AGENT_NAMES = ("left", "right", "third")
Plan = dict[str, Any]


def _num(x: float) -> int | float:
    """YAML gives ints for integral scalars; mimic it so both types get exercised."""
    return int(x) if float(x).is_integer() else x


@st.composite
def _time(draw: st.DrawFn, lo: int, hi: int) -> int | float:
    """A small integer, sometimes a half-integer, in ``[lo, hi + 0.5]``."""
    return _num(draw(st.integers(lo, hi)) + draw(st.sampled_from((0, 0, 0, 0.5))))


@st.composite
def _duration(draw: st.DrawFn) -> list[int | float]:
    """An option's ``[min, max]``; zero-length now and then, as instantaneous hand-overs are."""
    if draw(st.integers(0, 14)) == 7:  # a middle value: hypothesis favours the ends
        return [0, 0]
    lo = draw(_time(0, 5))
    return [lo, _num(lo + draw(_time(0, 3)))]


@st.composite
def _constraint(draw: st.DrawFn, events: list[str]) -> dict[str, Any]:
    """A constraint between two declared events, with every spelling of min/max."""
    a, b = draw(st.permutations(events))[:2]
    c: dict[str, Any] = {"from": a, "to": b}
    kind = draw(st.sampled_from(("default", "none", "negative", "positive", "positive")))
    lo: float = 0
    if kind == "none":
        c["min"] = None
        lo = -math.inf
    elif kind == "negative":
        lo = c["min"] = -draw(_time(1, 6))
    elif kind == "positive":
        lo = c["min"] = draw(_time(0, 8))
    up = draw(st.sampled_from(("default", "none", "inf", "window", "window", "window")))
    if up == "none":
        c["max"] = None
    elif up == "inf":
        c["max"] = math.inf
    elif up == "window":
        base = lo if math.isfinite(lo) else -draw(_time(0, 6))
        c["max"] = _num(base + draw(_time(0, 5)))
    return c


@st.composite
def _plans(draw: st.DrawFn, min_agents: int, max_agents: int, max_activities: int, max_milestones: int) -> Plan:
    """One plan; see :func:`plans`."""
    agents = list(AGENT_NAMES[: draw(st.integers(min_agents, max_agents))])
    plan: Plan = {"format": "chaski-plan/1", "name": "generated", "agents": agents}
    epoch = draw(st.sampled_from((None, "s", "origin")))
    if epoch is not None:
        plan["epoch"] = epoch
    epoch = epoch or "s"
    milestones = [f"m{k}" for k in range(draw(st.integers(0, max_milestones)))]
    listed = ([epoch] if draw(st.booleans()) else []) + milestones
    if draw(st.booleans()) or listed:  # an empty list and no key mean the same
        plan["events"] = listed
    activities: list[dict[str, Any]] = []
    ends: list[str] = []
    for k in range(1, draw(st.integers(1, max_activities)) + 1):
        act: dict[str, Any] = {"id": f"A{k}"}
        if draw(st.integers(0, 3)) == 0:
            act["start"], act["end"] = f"go{k}", f"done{k}"
        n_opts = draw(st.sampled_from((1, 1, 2, 2, 3)))
        who = draw(st.permutations(agents))[: min(n_opts, len(agents))]
        act["options"] = {ag: draw(_duration()) for ag in who}
        activities.append(act)
        ends.append(end_of(act))
    plan["activities"] = activities
    events = events_of(plan)
    constraints = [draw(_constraint(events)) for _ in range(draw(st.integers(0, 3)))]
    if draw(st.integers(0, 3)) > 0:
        # Fig. 2 shape: a deadline on a finish line that some activity ends must precede.
        target = draw(st.sampled_from(milestones + ends))
        constraints.append({"from": epoch, "to": target, "min": 0, "max": draw(_time(2, 10))})
        if target in milestones:
            for e in ends:
                if draw(st.booleans()):
                    constraints.append({"from": e, "to": target} | ({"max": None} if draw(st.booleans()) else {}))
    if draw(st.booleans()) or constraints:
        plan["constraints"] = constraints
    return plan


def plans(min_agents: int = 2, max_agents: int = 3, max_activities: int = 4, max_milestones: int = 1) -> st.SearchStrategy[Plan]:
    """Random small well-formed plans, feasible or not."""
    return _plans(min_agents, max_agents, max_activities, max_milestones)


def _make_feasible(plan: Plan) -> Plan:
    """Drop constraints from the end until some component is feasible (without any, all are)."""
    plan = dict(plan)
    cons = list(plan.get("constraints") or [])
    while True:
        if "constraints" in plan:
            plan["constraints"] = cons
        if next(iter_feasible_components(plan), None) is not None:
            return plan
        cons.pop()  # never empty here: with no constraints every component is feasible


def small_feasible_plans(
    min_agents: int = 2, max_agents: int = 3, max_activities: int = 4, max_milestones: int = 1
) -> st.SearchStrategy[Plan]:
    """Like :func:`plans`, made feasible by dropping trailing constraints instead of filtering."""
    return plans(min_agents, max_agents, max_activities, max_milestones).map(_make_feasible)
