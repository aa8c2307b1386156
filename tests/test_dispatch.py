"""FAST-MAP-DISPATCH against the plan's own semantics: correct, deadlock-free, maximally flexible, agreeing."""

from __future__ import annotations

import copy
import math
import random
from pathlib import Path
from typing import Any

import brute
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from strategies import small_feasible_plans

from chaski_core import ica_map, parse_plan
from chaski_core.dispatch import CandidateTable, Dispatcher, at_once
from chaski_core.protocol import Claim, Execution, Heartbeat, LossClaim, Ready
from chaski_core.sim import SimConfig, simulate
from chaski_core.trace import Trace, check_trace, replay

ROOT = Path(__file__).resolve().parent.parent
FIG2: dict[str, Any] = yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text())
TWO_ARM: dict[str, Any] = yaml.safe_load((ROOT / "plans" / "barrett_two_arm.yaml").read_text())
SLOW = [HealthCheck.too_slow, HealthCheck.filter_too_much]


_TABLES: dict[str, CandidateTable] = {}


def table_of(doc: dict[str, Any]) -> CandidateTable:
    """Compiled once per distinct plan document (the two-arm scenario takes seconds)."""
    key = repr(doc)
    if key not in _TABLES:
        _TABLES[key] = CandidateTable.from_compiled(ica_map(parse_plan(doc)))
    return _TABLES[key]


def times_of(trace: Trace) -> dict[str, float]:
    return {e: t for e, (t, _) in trace.events.items()}


network = st.fixed_dictionaries(
    {
        "seed": st.integers(0, 10_000),
        "delay": st.sampled_from([0.0, 0.001, 0.01, 0.05]),
        "jitter": st.sampled_from([0.0, 0.002, 0.02]),
        "duplicate": st.sampled_from([0.0, 0.2, 0.6]),
    }
)


@settings(max_examples=200, deadline=None, suppress_health_check=SLOW)
@given(doc=small_feasible_plans(), net=network)
def test_simulated_runs_are_correct_deadlock_free_and_agree(doc: dict[str, Any], net: dict[str, Any]) -> None:
    result = simulate(table_of(doc), SimConfig(**net))
    assert result.completed, result.reason  # deadlock-free: a feasible plan without loss always completes
    assert result.agents_agree, result.histories
    assignment = dict(result.trace.assignments)
    violations = brute.valid_execution(doc, times_of(result.trace), assignment)
    assert not violations, violations  # correct, by the oracle's reading of the semantics
    assert not check_trace(parse_plan(doc), result.trace)
    assert all(s["divergences"] == 0 and s["late_claims"] == 0 for s in result.stats.values())


@settings(max_examples=60, deadline=None, suppress_health_check=SLOW)
@given(doc=small_feasible_plans(), net=network, lose=st.booleans())
def test_moving_onto_the_live_candidates_changes_no_decision(doc: dict[str, Any], net: dict[str, Any], lose: bool) -> None:
    """Re-rooting on every prune (1.0) and never (0.0) must give the same run, message for message."""
    plan = parse_plan(doc)
    victim = (plan.agents[net["seed"] % len(plan.agents)], plan.activities[0].end) if lose and len(plan.agents) > 1 else None
    never, always = (simulate(table_of(doc), SimConfig(**net, lose=victim, reroot=r)) for r in (0.0, 1.0))
    assert always.histories == never.histories
    assert (always.completed, always.reason) == (never.completed, never.reason)
    assert always.logs == never.logs
    for a in plan.agents:
        always.stats[a].pop("reroots")
        assert never.stats[a].pop("reroots") == 0
        assert always.stats[a] == never.stats[a]


@pytest.mark.parametrize("doc", [FIG2, TWO_ARM], ids=["fig2", "two_arm"])
def test_moving_onto_the_live_candidates_happens_and_changes_no_decision(doc: dict[str, Any]) -> None:
    never, always = (simulate(table_of(doc), SimConfig(seed=4, delay=0.01, jitter=0.01, reroot=r)) for r in (0.0, 0.25))
    assert always.completed and always.histories == never.histories and always.logs == never.logs
    assert all(s["reroots"] >= 1 for s in always.stats.values())  # 20 (31,464) candidates end as few


@pytest.mark.parametrize("doc", [FIG2, TWO_ARM], ids=["fig2", "two_arm"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shipped_plans_simulate_to_valid_traces(doc: dict[str, Any], seed: int) -> None:
    table = table_of(doc)
    result = simulate(table, SimConfig(seed=seed, delay=0.01, jitter=0.01, duplicate=0.1))
    assert result.completed and result.agents_agree, result.reason
    assert not brute.valid_execution(doc, times_of(result.trace), dict(result.trace.assignments))
    assert replay(table, result.trace).accepted


def test_simultaneous_claims_are_settled_the_same_way_everywhere() -> None:
    # Both agents claim the epoch at the same instant, and with no delay at all both claim
    # the first activities at the same instant too: one rule must pick the same winners.
    result = simulate(table_of(FIG2), SimConfig(seed=5, delay=0.0, jitter=0.0))
    assert result.completed and result.agents_agree
    assert sum(s["claims_rejected"] for s in result.stats.values()) >= 2
    assert result.trace.events["s"][1] == "left"  # the tie goes to the first agent in the plan


def _perturbations(
    doc: dict[str, Any], times: dict[str, float], agents: dict[str, str], rng: random.Random
) -> list[tuple[str, dict[str, float], dict[str, str]]]:
    """Corrupted copies of a valid schedule: each kind of violation the semantics names."""
    out: list[tuple[str, dict[str, float], dict[str, str]]] = []
    acts = brute.activities_of(doc)
    for act in acts:
        s, e = brute.start_of(act), brute.end_of(act)
        _, hi = act["options"][agents[act["id"]]]
        t = dict(times)
        t[e] = t[s] + hi + 0.5
        out.append(("duration", t, agents))
        others = [a for a in brute.agents_of(doc) if a not in act["options"]]
        if others:
            out.append(("agent", times, {**agents, act["id"]: others[0]}))
    for c in doc.get("constraints") or []:
        _, hi = brute.bounds_of(c)
        t = dict(times)
        if math.isfinite(hi):
            t[c["to"]] = t[c["from"]] + hi + 0.75
            out.append(("constraint", t, agents))
    by_agent: dict[str, list[dict[str, Any]]] = {}
    for act in acts:
        by_agent.setdefault(agents[act["id"]], []).append(act)
    for mine in by_agent.values():
        if len(mine) >= 2:
            x, y = sorted(mine, key=lambda a: times[brute.start_of(a)])[:2]
            t = dict(times)
            shift = t[brute.end_of(x)] - t[brute.start_of(y)] + 0.25 + (t[brute.end_of(x)] - t[brute.start_of(x)]) / 2
            for ev in (brute.start_of(y), brute.end_of(y)):
                t[ev] -= shift
            out.append(("overlap", t, agents))
    t = dict(times)
    victim = rng.choice(sorted(e for e in t if e != brute.epoch_of(doc)))  # the epoch is time 0 by definition
    t[victim] += rng.choice([-3.0, -1.0, 1.0, 3.0])
    out.append(("random", t, agents))
    return out


def _trace(doc: dict[str, Any], times: dict[str, float], agents: dict[str, str]) -> Trace:
    who: dict[str, str] = {}
    for act in brute.activities_of(doc):
        who[brute.start_of(act)] = who[brute.end_of(act)] = agents[act["id"]]
    first = brute.agents_of(doc)[0]
    return Trace(doc["name"], {e: (t, who.get(e, first)) for e, t in times.items()}, dict(agents))


@settings(max_examples=150, deadline=None, suppress_health_check=SLOW)
@given(doc=small_feasible_plans(), seed=st.integers(0, 2**32 - 1))
def test_replay_accepts_every_valid_schedule_and_rejects_corrupted_ones(doc: dict[str, Any], seed: int) -> None:
    """Maximal flexibility: schedules of components drawn from the brute-force enumeration."""
    rng = random.Random(seed)
    components = brute.feasible_components(doc)
    table = table_of(doc)
    for agents, orders in rng.sample(components, min(3, len(components))):
        times = brute.sample_schedule(doc, agents, orders, rng)
        assert not brute.valid_execution(doc, times, agents)
        result = replay(table, _trace(doc, times, agents))
        assert result.accepted, (agents, orders, times, result)
        for kind, bad_times, bad_agents in _perturbations(doc, times, agents, rng):
            truth = brute.valid_execution(doc, bad_times, bad_agents)
            verdict = replay(table, _trace(doc, bad_times, bad_agents))
            assert verdict.accepted == (not truth), (kind, truth, verdict)
            assert bool(check_trace(table.plan, _trace(doc, bad_times, bad_agents))) == bool(truth)


def test_replay_reason_names_the_problem() -> None:
    table = table_of(FIG2)
    result = simulate(table, SimConfig(seed=1))
    times = times_of(result.trace)
    late = dict(result.trace.events)
    late["e"] = (25.0, late["e"][1])
    verdict = replay(table, Trace(result.trace.plan, late, result.trace.assignments))
    assert not verdict.accepted and verdict.event == "e" and "e can no longer be executed in time" in (verdict.reason or "")
    early = dict(result.trace.events)
    b = early["b"]
    early["b"] = (times["a"] + 1.0, b[1])
    verdict = replay(table, Trace(result.trace.plan, early, result.trace.assignments))
    assert not verdict.accepted and verdict.event == "b"


def _loss_plan() -> dict[str, Any]:
    return {
        "format": "chaski-plan/1",
        "name": "loss",
        "agents": ["left", "right"],
        "events": ["e"],
        "activities": [
            {"id": "A", "options": {"left": [1, 2]}},
            {"id": "B", "options": {"left": [2, 3], "right": [2, 3]}},
            {"id": "C", "options": {"left": [2, 3], "right": [2, 3]}},
        ],
        "constraints": [{"from": "s", "to": "e", "max": 40}, *({"from": f"{x}.end", "to": "e"} for x in "ABC")],
    }


def test_survivor_finishes_the_work_of_a_lost_agent() -> None:
    doc = _loss_plan()
    result = simulate(table_of(doc), SimConfig(seed=2, lose=("left", "A.end")))
    assert result.completed, result.reason
    assert result.agents_agree
    assert result.trace.assignments["B"] == result.trace.assignments["C"] == "right"
    assert not brute.valid_execution(doc, times_of(result.trace), dict(result.trace.assignments))


def test_loss_that_leaves_no_candidate_fails_with_a_reason() -> None:
    result = simulate(table_of(FIG2), SimConfig(seed=0, lose=("left", "a")))
    assert not result.completed
    assert result.reason is not None and "left lost" in result.reason
    assert result.sim_end < 30  # it fails when the loss is noticed, it does not run to the horizon


def _gap_plan() -> dict[str, Any]:
    """Either agent may do any activity; a3 waits 3 s after a1 and a2 end: a gap with no robot busy."""
    doc: dict[str, Any] = yaml.safe_load((ROOT / "plans" / "either_does_either.yaml").read_text())
    return doc


@pytest.mark.parametrize("stalled", [("left", "right"), ("left",), ("right",)])
def test_agents_stalled_past_the_loss_timeout_go_on_as_one_team(stalled: tuple[str, ...]) -> None:
    """A pause longer than the loss timeout (a machine that stops and goes on) makes agents claim
    each other lost. The first loss claim in the common order stands; the agent it names stops,
    and its own claims are void: one team finishes the plan, each activity done once."""
    doc = _gap_plan()
    table = table_of(doc)
    # a1 and a2 end by 4.6 s at the latest (start by 0.6, at most 4 s), a3 starts 3 s after both
    cfg = SimConfig(seed=3, loss_timeout=1.0, stall=(stalled, 4.7, 2.5))
    result = simulate(table, cfg)
    assert result.completed, result.reason
    assert result.agents_agree, result.histories  # the stopped agent's history is a prefix of the team's
    gone = [a for a in doc["agents"] if any("declared lost by" in line for line in result.logs[a])]
    assert len(gone) == 1, result.logs
    (survivor,) = set(doc["agents"]) - set(gone)
    assert all(p == survivor for e, (_, p) in result.trace.events.items() if e.startswith("a3"))
    assert not brute.valid_execution(doc, times_of(result.trace), dict(result.trace.assignments))
    if len(stalled) == 1:
        assert gone == list(stalled)  # the one that paused is the one the other declared lost
    else:
        # both claim at the same instant: the claim of the agent first in the plan's list stands
        assert gone == ["right"] and any("is void" in line for line in result.logs["left"])


def test_a_claim_by_an_agent_declared_lost_first_is_void_and_it_stops() -> None:
    """The rule on one dispatcher, message by message: two crossing loss claims."""
    table = table_of(_gap_plan())
    h = table.plan_hash
    for me in ("left", "right"):
        d = Dispatcher(table, me, settle=0.05, loss_timeout=1.0)
        at_once(d, d.start(-1.0), -1.0)
        at_once(d, d.tick(-0.99), -0.99)
        peer = "right" if me == "left" else "left"
        # the peer claims me lost for 0.30; my own claim (peer lost) would be for 0.31
        at_once(d, d.on_message(LossClaim(peer, h, 7, 0.30, me), 0.0), 0.0)
        d.claims._add_pending(LossClaim(me, h, 99, 0.31, peer))
        at_once(d, d.tick(0.5), 0.5)
        assert d.declared_lost == (peer, 0.30)
        assert d.failure is not None and "declared lost by" in d.failure
        assert me in d.lost and peer not in d.lost
    # the other order: my claim first, the peer's is void
    d = Dispatcher(table, "left", settle=0.05, loss_timeout=1.0)
    at_once(d, d.start(-1.0), -1.0)
    at_once(d, d.on_message(LossClaim("right", h, 7, 0.31, "left"), 0.0), 0.0)
    d.claims._add_pending(LossClaim("left", h, 99, 0.30, "right"))
    at_once(d, d.tick(0.5), 0.5)
    assert d.declared_lost is None and d.lost == {"right"}
    assert any("is void" in line for line in d.log)


def test_a_claim_that_i_am_lost_heard_too_late_stops_me_if_it_came_first() -> None:
    """Crossing loss claims where the peer's reached me after I resolved my own (it took longer
    than D): the common order puts the peer's first, so the team went on without me: I stop."""
    table = table_of(_gap_plan())
    h = table.plan_hash
    d = Dispatcher(table, "right", settle=0.05, loss_timeout=1.0)
    at_once(d, d.start(-1.0), -1.0)
    at_once(d, d.on_message(Claim("left", h, 1, 0.0, ("s",), ("left",)), -0.99), -0.99)  # left claims the epoch
    d.claims._add_pending(LossClaim("right", h, 99, 0.31, "left"))
    at_once(d, d.tick(0.4), 0.4)  # mine stood here: left lost at 0.31
    assert d.lost == {"left"} and d.failure is None
    at_once(d, d.on_message(LossClaim("left", h, 7, 0.30, "right"), 0.45), 0.45)  # left's, for 0.30: first in the order
    assert d.declared_lost == ("left", 0.30) and d.failure is not None and "heard only at 0.450" in d.failure
    assert d.stats.late_claims == 1
    # the same claim for a later instant than mine is void: left was declared lost first
    d = Dispatcher(table, "right", settle=0.05, loss_timeout=1.0)
    at_once(d, d.start(-1.0), -1.0)
    at_once(d, d.on_message(Claim("left", h, 1, 0.0, ("s",), ("left",)), -0.99), -0.99)  # left claims the epoch
    d.claims._add_pending(LossClaim("right", h, 99, 0.31, "left"))
    at_once(d, d.tick(0.4), 0.4)
    at_once(d, d.on_message(LossClaim("left", h, 7, 0.32, "right"), 0.45), 0.45)
    assert d.declared_lost is None and d.failure is None and any("came late and is void" in x for x in d.log)


def _after_a1_and_a2(me: str) -> tuple[Dispatcher, str]:
    """A dispatcher that rejoins at 3.6 from the history of a run of ``_gap_plan`` (left did a1,
    right a2, both ended by 3.5; a3 may start from 6.5), then hears nothing until 6.55: its
    process was paused, as bench/mutual_loss.py pauses both agents."""
    table = table_of(_gap_plan())
    h = table.plan_hash
    history = [
        Execution("left", h, "s", 0.0, "left"),
        Execution("left", h, "a1.start", 0.1, "left"),
        Execution("right", h, "a2.start", 0.1, "right"),
        Execution("left", h, "a1.end", 3.2, "left"),
        Execution("right", h, "a2.end", 3.5, "right"),
    ]
    d = Dispatcher(table, me, settle=0.05, loss_timeout=1.0)
    at_once(d, d.resume(history, 3.5, 3.6, 10**9), 3.6)
    return d, h


@pytest.mark.parametrize("me", ["left", "right"])
def test_a_loss_claim_is_void_where_the_agent_it_names_executed_work_claimed_after_it(me: str) -> None:
    """Both agents paused past the loss timeout, resumed a few ms apart: left took right's
    heartbeat first and claimed a3 for 6.600; right ticked first and claimed left lost for 6.605,
    before it heard left's claim. At 6.605 left is running a3, granted by every agent: the loss
    claim would strand it (the plan fails: no candidate left does a3 without left). It is void at
    both agents, and the team goes on as two (CI, 2026-12-20: tests/test_ros_launch.py)."""
    d, h = _after_a1_and_a2(me)
    if me == "right":
        at_once(d, d.tick(6.555), 6.555)  # its first call after the pause: left silent since 3.6
        assert "left" in d.claims.loss_claimed
        at_once(d, d.on_message(Claim("left", h, 5, 6.600, ("a3.start",), ("left",)), 6.556), 6.556)
    else:
        at_once(d, d.on_message(Heartbeat("right", h, 3.55), 6.549), 6.549)  # heard before its first tick
        assert d.claims.loss_claimed == set()
        at_once(d, d.tick(6.550), 6.550)
        assert any(c.events == ("a3.start",) for c in d.claims.my_claims)
        at_once(d, d.on_message(LossClaim("right", h, 9, 6.605, "left"), 6.556), 6.556)
    at_once(d, d.tick(6.7), 6.7)
    assert d.failure is None and d.declared_lost is None and d.lost == set(), d.log
    assert d.history()["a3.start"][1] == "left"
    assert any("is lost is void: left executed a3.start at " in line for line in d.log), d.log
    if me == "right":
        # right's own claim was void, so it may claim again once left is silent for a timeout
        assert "left" not in d.claims.loss_claimed


def test_a_loss_claim_made_after_the_named_agent_was_heard_stands() -> None:
    """The other side of the line: left's a3 claim is for 6.500, more than D before right's loss
    claim for 6.605 (it was sent before right gave up, so right's silence was real: nothing came
    in (5.555, 6.555]). The claim stands and the plan fails at right: a3 is left's."""
    d, h = _after_a1_and_a2("right")
    at_once(d, d.on_message(Claim("left", h, 5, 6.500, ("a3.start",), ("left",)), 6.40), 6.40)
    d.claims._add_pending(LossClaim("right", h, 99, 6.605, "left"))
    at_once(d, d.tick(6.7), 6.7)
    assert d.history()["a3.start"] == (6.5, "left")
    assert d.lost == {"left"} and d.failure is not None and "needs it for unfinished work" in d.failure


def test_bad_messages_are_counted_and_dropped() -> None:
    table = table_of(FIG2)
    d = Dispatcher(table, "left")
    d.start(-1.0)
    h = table.plan_hash
    bad = [
        object(),
        Claim("right", "sha256:other", 1, 0.0, ("s",), ("right",)),
        Claim("right", h, 2, 0.0, ("nowhere",), ("right",)),
        Claim("right", h, 3, float("nan"), ("s",), ("right",)),
        Claim("right", h, 4, 0.0, ("s", "a"), ("right",)),
        Claim("mallory", h, 5, 0.0, ("s",), ("mallory",)),
        Execution("right", h, "s", 0.0, "mallory"),
        Ready("right", h, "zz", 0.0),
        LossClaim("right", h, 6, 0.0, "nobody"),
    ]
    for msg in bad:
        d.on_message(msg, -0.9)
    assert d.stats.foreign == 1
    assert d.stats.malformed == len(bad) - 1
    assert not d.executed.any()
    d.on_message(Heartbeat("right", h, -0.9), -0.9)
    assert d.failure is None


def test_duplicated_and_reordered_messages_are_applied_once() -> None:
    result = simulate(table_of(FIG2), SimConfig(seed=9, delay=0.01, jitter=0.03, duplicate=0.9))
    assert result.completed and result.agents_agree
    assert sum(s["duplicates"] for s in result.stats.values()) > 10
    assert all(s["divergences"] == 0 for s in result.stats.values())


def test_settle_shorter_than_the_delay_is_detected_not_hidden() -> None:
    # The settle rule's assumption broken on purpose: claims arrive after they are due.
    result = simulate(table_of(FIG2), SimConfig(seed=3, delay=0.05, settle=0.01))
    late = sum(s["late_claims"] for s in result.stats.values())
    assert late > 0
    if result.completed:
        assert not brute.valid_execution(FIG2, times_of(result.trace), dict(result.trace.assignments))


@settings(max_examples=40, deadline=None, suppress_health_check=SLOW)
@given(doc=small_feasible_plans(), seed=st.integers(0, 1000))
def test_lose_any_agent_never_hangs(doc: dict[str, Any], seed: int) -> None:
    plan = parse_plan(doc)
    assume(len(plan.agents) >= 2 and plan.activities)
    victim = plan.agents[seed % len(plan.agents)]
    event = plan.activities[seed % len(plan.activities)].start
    doc2 = copy.deepcopy(doc)
    result = simulate(table_of(doc2), SimConfig(seed=seed, lose=(victim, event)))
    if result.completed:
        assert not brute.valid_execution(doc, times_of(result.trace), dict(result.trace.assignments))
    else:
        assert result.reason
    assert result.agents_agree


# ---------------------------------------------------------------- claims need D of notice: dead ends


def plan_doc(
    name: str, acts: dict[str, dict[str, list[float]]], cons: list[tuple[str, str, float, float | None]]
) -> dict[str, Any]:
    """A chaski-plan/1 dict with a milestone ``e`` after every activity's end."""
    agents = sorted({g for options in acts.values() for g in options})
    constraints: list[dict[str, Any]] = [{"from": u, "to": v, "min": lo, "max": hi} for u, v, lo, hi in cons]
    constraints += [{"from": f"{a}.end", "to": "e"} for a in acts]
    return {
        "format": "chaski-plan/1",
        "name": name,
        "agents": agents,
        "events": ["e"],
        "activities": [{"id": a, "options": o} for a, o in acts.items()],
        "constraints": constraints,
    }


def assert_completes_validly(doc: dict[str, Any], config: SimConfig) -> None:
    result = simulate(table_of(doc), config)
    assert result.completed and result.agents_agree, result.reason
    assert not brute.valid_execution(doc, times_of(result.trace), dict(result.trace.assignments))
    assert not check_trace(parse_plan(doc), result.trace)


def test_milestone_rides_along_with_the_end_that_enables_it() -> None:
    # X can start at D = 0.01 at the earliest and lasts exactly 1, so X.end = 1.01 and e <= 1.015:
    # e, enabled only by X.end, must be in X.end's claim (a claim of its own would be at 1.02).
    doc = plan_doc("ride-along", {"X": {"a": [1.0, 1.0]}, "Y": {"b": [0.5, 0.5]}}, [("s", "e", 0, 1.015)])
    assert_completes_validly(doc, SimConfig(seed=0, delay=0.0))


@pytest.mark.parametrize("seed", range(6))
def test_robot_is_not_let_finish_so_early_that_a_later_claim_has_no_room(seed: int) -> None:
    # R.start waits for Q.end = 3.01 and is claimed separately, so R.start >= 3.02, and
    # R.start <= P.end + 1.5 then needs P.end >= 1.52: D-aware, not 1.51 (the plain window).
    acts = {"P": {"a": [1.0, 1.515]}, "Q": {"b": [3.0, 3.0]}, "R": {"a": [1.0, 1.0]}}
    doc = plan_doc(
        "early-finish",
        acts,
        [("s", "P.start", 0, 0.01), ("s", "Q.start", 0, 0.01), ("Q.end", "R.start", 0, None), ("P.end", "R.start", 0, 1.5)],
    )
    assert_completes_validly(doc, SimConfig(seed=seed, delay=0.0))


THREE = ("left", "right", "third")


def three(*durations: tuple[float, float]) -> dict[str, list[float]]:
    return {g: list(d) for g, d in zip(THREE, durations, strict=True)}


def test_choice_avoids_candidates_that_a_claim_chain_can_no_longer_finish() -> None:
    # random_plan(6, 3, 483): with A5 started at 1.52, A6.start <= 4.02; third starting A4 would leave
    # only A6 by left after A2 (A2.end >= 4.02, so A6.start >= 4.02 + D): a dead end the D-aware
    # windows see, so right's A5 is made to end just in time for A6 in the same claim.
    acts = {
        "A1": three((4.5, 5.5), (0.5, 1.5), (8.0, 9.5)),
        "A2": three((4.0, 4.5), (1.5, 2.0), (5.0, 10.0)),
        "A3": three((4.5, 5.0), (7.0, 7.5), (2.0, 3.5)),
        "A4": three((7.5, 9.5), (3.0, 4.0), (1.5, 2.0)),
        "A5": three((8.5, 9.5), (2.5, 8.0), (0.5, 1.5)),
        "A6": three((6.0, 7.0), (1.5, 5.0), (7.5, 8.5)),
    }
    cons: list[tuple[str, str, float, float | None]] = [
        ("A3.start", "A1.start", -2.5, 8.0),
        ("A3.start", "A2.start", -2.0, 8.0),
        ("A3.start", "A4.start", 2.5, 12.5),
        ("A1.start", "A2.start", -2.5, 7.5),
        ("A1.start", "A4.start", 2.0, 12.0),
        ("A1.start", "A6.start", 2.0, 11.5),
        ("A2.start", "A4.start", 1.5, 11.5),
        ("A4.start", "A6.start", -2.5, 7.0),
        ("A4.start", "A5.start", -2.0, 8.5),
        ("A6.start", "A5.start", -2.5, 8.0),
        ("s", "e", 0, 16.0),
    ]
    doc = plan_doc("doomed-choice", acts, cons)
    assert_completes_validly(doc, SimConfig(seed=483, delay=0.0))
    assert_completes_validly(doc, SimConfig(seed=483, delay=0.01, jitter=0.02, duplicate=0.3))


def test_urgent_group_is_claimed_before_one_that_can_wait() -> None:
    # random_plan(6, 3, 323): after A1.end (~5.95) A6.start must come by 6.04, one claim round away;
    # right and third both claimed A5 (which could wait) and nobody claimed A6.
    acts = {
        "A1": three((1.0, 2.0), (5.0, 7.5), (2.5, 3.0)),
        "A2": three((1.0, 3.5), (7.0, 8.0), (6.0, 6.5)),
        "A3": three((2.5, 4.5), (7.0, 7.5), (0.5, 2.0)),
        "A4": three((7.0, 10.0), (2.0, 2.5), (3.5, 6.5)),
        "A5": three((8.0, 10.0), (3.5, 6.0), (6.5, 7.5)),
        "A6": three((2.0, 3.0), (7.5, 8.0), (9.0, 10.0)),
    }
    cons: list[tuple[str, str, float, float | None]] = [
        ("A2.start", "A3.start", -3.0, 8.5),
        ("A2.start", "A1.start", -2.5, 8.5),
        ("A3.start", "A1.start", -3.5, 7.5),
        ("A3.end", "A5.start", 0.0, 7.5),
        ("A1.end", "A5.start", 0.0, 7.5),
        ("A1.end", "A6.start", 0.0, 9.0),
        ("A5.start", "A6.start", -3.5, 8.5),
        ("A6.start", "A4.start", -3.0, 8.5),
        ("s", "e", 0, 15.0),
    ]
    assert_completes_validly(plan_doc("urgent-first", acts, cons), SimConfig(seed=323, delay=0.01, jitter=0.02, duplicate=0.3))


def test_robots_running_at_once_get_finish_windows_of_one_common_candidate() -> None:
    # random_plan(6, 3, 291): A4.start <= 4.30 after A5 starts, and either right (after A3) or third
    # (after A6) must be free by 4.26 to start it; each robot was told it may be late, as the other
    # one might hurry, so both were late.
    acts = {
        "A1": three((1.5, 2.0), (6.0, 6.5), (8.0, 8.5)),
        "A2": three((4.5, 5.5), (7.0, 9.5), (1.0, 3.5)),
        "A3": three((7.5, 9.5), (4.0, 5.5), (1.5, 2.0)),
        "A4": three((0.5, 3.0), (9.0, 10.0), (7.0, 8.5)),
        "A5": three((8.5, 9.5), (3.5, 8.0), (0.5, 1.5)),
        "A6": three((7.5, 8.0), (0.5, 1.0), (1.5, 3.5)),
    }
    cons: list[tuple[str, str, float, float | None]] = [
        ("A2.start", "A1.start", -2.5, 8.0),
        ("A2.start", "A3.start", -2.5, 9.0),
        ("A1.start", "A3.start", -3.5, 8.0),
        ("A1.start", "A6.start", 2.0, 13.0),
        ("A1.end", "A4.start", 0.0, 9.0),
        ("A3.start", "A6.start", 2.0, 13.0),
        ("A3.start", "A4.start", 2.0, 14.0),
        ("A6.start", "A4.start", -3.5, 8.5),
        ("A4.start", "A5.start", -2.5, 9.0),
        ("s", "e", 0, 20.0),
    ]
    assert_completes_validly(plan_doc("joint-finish", acts, cons), SimConfig(seed=291, delay=0.01, jitter=0.02, duplicate=0.3))


@pytest.mark.parametrize("seed", range(20))
def test_next_activity_of_the_agent_costs_a_claim_even_when_the_network_implies_the_order(seed: int) -> None:
    # random_plan(6, 3, 827), reduced: with P by a (at most 3 long) R.start >= P.start + 3 implies
    # P.end <= R.start, so the candidate's network holds no such edge; R.start still waits for P.end
    # (a's previous activity in y), one claim later. Q.start at P.start + 2 fixes R.start at
    # P.start + 3, so P's robot must be done by P.start + 3 - 2D, not P.start + 3 - D.
    acts = {"P": {"a": [2.9, 3.0], "c": [2.9, 4.0]}, "R": {"a": [1.0, 1.0]}, "Q": {"b": [0.5, 0.5]}}
    cons: list[tuple[str, str, float, float | None]] = [
        ("P.start", "R.start", 3.0, None),
        ("R.start", "Q.start", -1.0, None),
        ("s", "e", 0, 10.0),
    ]
    assert_completes_validly(plan_doc("next-activity", acts, cons), SimConfig(seed=seed, delay=0.01, jitter=0.02, duplicate=0.3))


def test_finish_window_keeps_room_for_a_milestone_that_is_simultaneous_only_elsewhere() -> None:
    # random_plan(6, 3, 995): e is simultaneous with A4.end in two candidates, so it was skipped
    # as a successor of A4.end in all of them; in the one left, e <= 14 follows A4.end >= 13.96 in
    # a claim of its own (A6.end, also due then, keeps it from riding along), so third's robot
    # must be done by 14 - 2D = 13.92, not 13.96.
    acts = {
        "A1": three((2.0, 4.0), (5.0, 5.5), (7.0, 10.0)),
        "A2": three((4.0, 7.0), (8.5, 9.5), (2.0, 3.5)),
        "A3": three((1.0, 1.5), (9.5, 10.0), (3.0, 6.5)),
        "A4": three((1.5, 3.5), (0.5, 1.0), (4.5, 6.5)),
        "A5": three((5.0, 8.0), (0.5, 1.0), (2.5, 3.5)),
        "A6": three((4.0, 6.5), (9.0, 9.5), (1.0, 3.0)),
    }
    cons: list[tuple[str, str, float, float | None]] = [
        ("A2.start", "A1.start", -1.0, 5.5),
        ("A2.start", "A3.start", 0.0, 7.0),
        ("A1.start", "A3.start", -0.5, 6.5),
        ("A1.start", "A6.start", 5.5, 12.0),
        ("A3.end", "A6.start", 0.0, 6.0),
        ("A3.start", "A4.start", 5.0, 10.5),
        ("A6.start", "A4.start", -0.5, 4.5),
        ("A6.start", "A5.start", -0.5, 5.5),
        ("A4.start", "A5.start", -1.0, 5.0),
        ("s", "e", 0, 14.0),
    ]
    doc = plan_doc("milestone-partner", acts, cons)
    assert_completes_validly(doc, SimConfig(seed=995, delay=0.01, jitter=0.02, duplicate=0.3))


@pytest.mark.parametrize("settle", [0.02, 0.5])
def test_a_dispatcher_prepared_before_it_starts_decides_as_one_that_was_not(
    monkeypatch: pytest.MonkeyPatch, settle: float
) -> None:
    """``prepare`` moves the work before the epoch out of ``start`` (a node does it while loading the
    plan): the runs must be the same, message for message, as where ``start`` does it itself."""
    from chaski_core.families import FAMILIES

    docs = [yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text())]
    docs += [FAMILIES[name](seed) for name in ("paper", "milestones", "three") for seed in (1, 2)]
    runs: dict[bool, list[Any]] = {}
    for early in (False, True):
        if early:
            made = Dispatcher.__init__

            def prepared(self: Dispatcher, *a: Any, _made: Any = made, **k: Any) -> None:
                _made(self, *a, **k)
                self.prepare()

            monkeypatch.setattr(Dispatcher, "__init__", prepared)
        runs[early] = []
        for doc in docs:
            table = CandidateTable.from_compiled(ica_map(parse_plan(doc)))
            for seed in (1, 2):
                r = simulate(table, SimConfig(seed=seed, settle=settle, delay=0.005, jitter=0.005, robot_timing="high"))
                runs[early].append((r.completed, r.reason, r.histories, r.logs, r.stats))
    assert runs[True] == runs[False]
    assert sum(c for c, *_ in runs[False]) >= len(runs[False]) // 2  # the runs did something worth comparing
