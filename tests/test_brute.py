"""Tests of the brute-force oracle itself, against hand-worked truths."""

from __future__ import annotations

import copy
import itertools
import math
import random
from typing import Any

import pytest
from brute import (
    component_constraints,
    consistent,
    counts,
    events_of,
    feasible_components,
    sample_schedule,
    valid_execution,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import plans, small_feasible_plans

FIG2: dict[str, Any] = {
    "format": "chaski-plan/1",
    "name": "paper-fig2-four-balls",
    "agents": ["left", "right"],
    "epoch": "s",
    "events": ["s", "e"],
    "activities": [
        {"id": "RB1", "start": "a", "end": "b", "options": {"left": [8, 10], "right": [11, 13]}},
        {"id": "RB2", "start": "c", "end": "d", "options": {"left": [8, 10], "right": [11, 13]}},
        {"id": "RB3", "start": "f", "end": "g", "options": {"left": [11, 13], "right": [8, 10]}},
        {"id": "RB4", "start": "h", "end": "i", "options": {"left": [11, 13], "right": [8, 10]}},
    ],
    "constraints": [
        {"from": "s", "to": "e", "min": 0, "max": 20},
        {"from": "b", "to": "e", "min": 0, "max": None},
        {"from": "d", "to": "e", "min": 0, "max": None},
        {"from": "g", "to": "e", "min": 0, "max": None},
        {"from": "i", "to": "e", "min": 0, "max": None},
    ],
}

# Left does RB1, RB2 then right RB3, RB4 back to back, everything done by e = 18.
FIG2_RUN: dict[str, float] = {"s": 0, "a": 0, "b": 8, "c": 8, "d": 16, "f": 0, "g": 8, "h": 8, "i": 16, "e": 18}
FIG2_WHO = {"RB1": "left", "RB2": "left", "RB3": "right", "RB4": "right"}

# A uses the default event names, B custom ones; both on the single agent.
SOLO: dict[str, Any] = {
    "format": "chaski-plan/1",
    "name": "solo",
    "agents": ["solo"],
    "events": ["e"],
    "activities": [
        {"id": "A", "options": {"solo": [3, 4]}},
        {"id": "B", "start": "b0", "end": "b1", "options": {"solo": [3, 4]}},
    ],
    "constraints": [{"from": "s", "to": "e", "max": 5}, {"from": "A.end", "to": "e"}, {"from": "b1", "to": "e"}],
}


def test_fig2_counts() -> None:
    assert counts(FIG2) == (5, 20)


def test_fig2_components_by_hand() -> None:
    # Each agent does two balls (three or more exceed 20 s), except left doing RB3+RB4 (22 s).
    comps = feasible_components(FIG2)
    split = {frozenset(k for k, v in a.items() if v == "left") for a, _ in comps}
    pairs = {frozenset(p) for p in itertools.combinations(["RB1", "RB2", "RB3", "RB4"], 2)}
    assert split == pairs - {frozenset({"RB3", "RB4"})}
    assert all(sorted(map(len, o.values())) == [2, 2] for _, o in comps)


def test_events_and_defaults() -> None:
    assert events_of(SOLO) == ["s", "e", "A.start", "A.end", "b0", "b1"]
    assert events_of(FIG2) == ["s", "e", "a", "b", "c", "d", "f", "g", "h", "i"]


def test_deadline_too_short() -> None:
    assert counts(SOLO) == (0, 0)
    roomy = copy.deepcopy(SOLO)
    roomy["constraints"][0]["max"] = 8
    assert counts(roomy) == (1, 2)


def test_constraint_forces_order() -> None:
    plan = copy.deepcopy(SOLO)
    plan["agents"] = ["solo", "idle"]
    plan["constraints"] = [{"from": "s", "to": "A.start", "min": 5}, {"from": "s", "to": "b1", "max": 4.5}]
    assert feasible_components(plan) == [({"A": "solo", "B": "solo"}, {"solo": ("B", "A"), "idle": ()})]


def test_negative_min_and_null_bounds() -> None:
    plan = copy.deepcopy(SOLO)
    # B may end up to 5 s before A ends: room for B (3-4 s) to run just before A.
    plan["constraints"] = [{"from": "A.end", "to": "b1", "min": -5, "max": None}, {"from": "s", "to": "e", "min": None}]
    assert counts(plan) == (1, 2)
    plan["constraints"][0]["min"] = -2  # now B cannot fit before A
    assert counts(plan) == (1, 1)
    plan["constraints"] = [{"from": "A.end", "to": "b1", "min": -2, "max": -1}]
    assert counts(plan) == (0, 0)  # B would end 1-2 s before A, but durations 3-4 forbid overlap


def test_consistent_basics() -> None:
    assert consistent(["x", "y"], [("x", "y", 1, 2)])
    assert not consistent(["x", "y"], [("x", "y", 2, 1)])
    assert consistent(["x", "y", "z"], [("x", "y", 1, 1), ("y", "z", 1, 1), ("x", "z", 2, 2)])
    assert not consistent(["x", "y", "z"], [("x", "y", 1, 1), ("y", "z", 1, 1), ("x", "z", 0, 1.75)])
    # Exact on the binary values given: float 0.1 + float 0.2 exceeds float 0.3, a real negative cycle.
    assert consistent(["x", "y", "z"], [("x", "y", 0.5, 0.5), ("y", "z", 0.25, 0.25), ("x", "z", 0.75, 0.75)])
    assert not consistent(["x", "y", "z"], [("x", "y", 0.1, 0.1), ("y", "z", 0.2, 0.2), ("x", "z", 0.3, 0.3)])
    assert consistent(["x", "y"], [("x", "y", -math.inf, math.inf)])


def test_component_constraints_fig2() -> None:
    cons = component_constraints(FIG2, FIG2_WHO, {"left": ("RB2", "RB1"), "right": ("RB3", "RB4")})
    assert ("s", "e", 0, 20) in cons and ("b", "e", 0, math.inf) in cons
    assert ("s", "a", 0, math.inf) in cons and ("a", "b", 8, 10) in cons and ("f", "g", 8, 10) in cons
    assert ("d", "a", 0, math.inf) in cons and ("g", "h", 0, math.inf) in cons
    assert len(cons) == 5 + 9 + 4 + 2


def test_valid_run_is_valid() -> None:
    assert valid_execution(FIG2, FIG2_RUN, FIG2_WHO) == []


@pytest.mark.parametrize(
    ("times_patch", "who_patch", "kind"),
    [  # None deletes the key
        ({"e": None}, {}, "missing event"),
        ({"z": 3}, {}, "extra event"),
        ({}, {"RB1": "third"}, "no option"),
        ({}, {"RB9": "left"}, "unknown activity"),
        ({}, {"RB4": None}, "unassigned activity"),
        ({"b": 7.5}, {}, "duration"),
        ({"e": 21}, {}, "constraint"),
        ({"e": 15}, {}, "constraint"),
        ({"s": 1}, {}, "before epoch"),
        ({"c": 7, "d": 15}, {}, "overlap"),
        ({}, {"RB3": "left", "RB4": "left"}, "overlap"),
    ],
)
def test_valid_execution_catches(times_patch: dict[str, float | None], who_patch: dict[str, str | None], kind: str) -> None:
    times = {k: v for k, v in (FIG2_RUN | times_patch).items() if v is not None}
    who = {k: v for k, v in (FIG2_WHO | who_patch).items() if v is not None}
    problems = valid_execution(FIG2, times, who)
    assert any(p.startswith(kind + ":") for p in problems), problems


def test_zero_duration_occupancy() -> None:
    plan = copy.deepcopy(SOLO)
    plan["activities"][1]["options"]["solo"] = [0, 0]
    plan["constraints"] = []
    who = {"A": "solo", "B": "solo"}
    at = {"s": 0.0, "e": 9.0, "A.start": 2.0, "A.end": 5.0}
    for instant, ok in [(2.0, True), (5.0, True), (1.0, True), (3.5, False)]:
        problems = valid_execution(plan, at | {"b0": instant, "b1": instant}, who)
        assert (problems == []) is ok, (instant, problems)


def test_sample_schedule_fig2() -> None:
    rng = random.Random(2024)
    for assignment, orders in feasible_components(FIG2):
        for _ in range(5):
            times = sample_schedule(FIG2, assignment, orders, rng)
            assert times["s"] == 0
            assert valid_execution(FIG2, times, assignment, tol=1e-9) == []
            for a, b, lo, hi in component_constraints(FIG2, assignment, orders):
                assert lo - 1e-9 <= times[b] - times[a] <= hi + 1e-9


def test_sample_schedule_rejects_infeasible() -> None:
    with pytest.raises(ValueError, match="inconsistent"):
        sample_schedule(SOLO, {"A": "solo", "B": "solo"}, {"solo": ("A", "B")}, random.Random(0))


def _bellman_ford(events: list[str], cons: list[tuple[str, str, float, float]]) -> bool:
    """A second, float-based consistency check (bounds in tests are dyadic, so exact)."""
    edges = [(a, b, hi) for a, b, _, hi in cons if hi < math.inf] + [(b, a, -lo) for a, b, lo, _ in cons if lo > -math.inf]
    dist = dict.fromkeys(events, 0.0)
    for _ in range(len(events)):
        changed = False
        for a, b, w in edges:
            if dist[a] + w < dist[b]:
                dist[b], changed = dist[a] + w, True
        if not changed:
            return True
    return False


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plans())
def test_consistent_agrees_with_bellman_ford(plan: dict[str, Any]) -> None:
    events = events_of(plan)
    acts = [a["id"] for a in plan["activities"]]
    opts = [list(a["options"]) for a in plan["activities"]]
    for choice in itertools.product(*opts):
        who = dict(zip(acts, choice, strict=True))
        # All activities in one chain per agent, plan order: enough to exercise both verdicts.
        orders = {ag: tuple(a for a in acts if who[a] == ag) for ag in plan["agents"]}
        cons = component_constraints(plan, who, orders)
        assert consistent(events, cons) == _bellman_ford(events, cons)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_feasible_plans(), st.randoms(use_true_random=False))
def test_sampled_schedules_are_valid(plan: dict[str, Any], rng: random.Random) -> None:
    comps = feasible_components(plan)
    assert comps
    for assignment, orders in comps[:8]:
        times = sample_schedule(plan, assignment, orders, rng)
        assert valid_execution(plan, times, assignment, tol=1e-9) == []
