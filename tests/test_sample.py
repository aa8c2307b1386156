"""Candidates drawn from the decision diagram (chaski_core.sample) against brute force and the plan's semantics."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import brute
import pytest
import yaml

from chaski_core import parse_plan
from chaski_core.baseline import component_stns
from chaski_core.bench import random_plan
from chaski_core.diagram import decision_diagram
from chaski_core.dispatch import CandidateTable
from chaski_core.errors import ChaskiError
from chaski_core.sample import agreeing_components, assignment_representatives, sampled_components
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent
PLANS = ROOT / "plans"


def _key(agents: Any, orders: Any) -> tuple[Any, ...]:
    return tuple(sorted(agents.items())), tuple(sorted((g, tuple(o)) for g, o in orders.items() if o))


def _docs() -> list[dict[str, Any]]:
    fig2 = yaml.safe_load((PLANS / "paper_fig2.yaml").read_text())
    return [fig2, *(random_plan(n, 2, seed=s) for n, s in ((4, 1), (5, 2), (5, 7))), random_plan(4, 3, seed=3)]


@pytest.mark.parametrize("doc", _docs(), ids=lambda d: str(d["name"]))
def test_every_component_kept_when_n_reaches_the_count_and_a_spread_subset_below(doc: dict[str, Any]) -> None:
    truth = {_key(a, o) for a, o in brute.feasible_components(doc)}
    dg = decision_diagram(parse_plan(doc))
    assert dg.components_feasible == len(truth)
    every = sampled_components(dg, len(truth) + 3)
    assert {_key(c.agents, c.orders) for c in every.components} == truth
    # each network is the one the component-STN baseline compiles for that component on its own
    base = {_key(c.agents, c.orders): sorted(c.network) for c in component_stns(parse_plan(doc)).components}
    for c in every.components:
        mine, theirs = sorted(c.network), base[_key(c.agents, c.orders)]
        assert [(u, v) for u, v, _ in mine] == [(u, v) for u, v, _ in theirs]
        assert all(abs(a[2] - b[2]) <= 1e-9 for a, b in zip(mine, theirs, strict=True))
    assert every.components_feasible == len(truth)
    n = max(1, len(truth) // 3)
    some = sampled_components(dg, n)
    keys = [_key(c.agents, c.orders) for c in some.components]
    assert len(keys) == n and len(set(keys)) == n and set(keys) <= truth
    assignments = {a for a, _ in truth}
    wide = sampled_components(dg, max(len(assignments), min(len(truth), 2)))
    assert {_key(c.agents, c.orders)[0] for c in wide.components} == assignments  # every assignment stays open
    reps = assignment_representatives(dg)
    assert len(reps) == len(assignments) == dg.assignments_feasible
    assert {_key(*dg.candidate(i))[0] for i in reps} == assignments
    again = sampled_components(dg, n).components  # every agent draws the same set, the same networks
    assert [(_key(c.agents, c.orders), list(c.network)) for c in again] == [
        (_key(c.agents, c.orders), list(c.network)) for c in some.components
    ]


@pytest.mark.parametrize("doc", _docs(), ids=lambda d: str(d["name"]))
def test_components_drawn_after_a_history_are_those_that_agree_with_it(doc: dict[str, Any]) -> None:
    """After a prefix of a schedule (the brute force's component, times drawn in its windows), the
    components drawn are every component whose own network allows that prefix, with the networks
    the baseline compiles for them; asked for fewer, that many of them."""
    comps = brute.feasible_components(doc)
    plan = parse_plan(doc)
    base = {_key(c.agents, c.orders): sorted(c.network) for c in component_stns(plan).components}
    events, epoch = brute.events_of(doc), brute.epoch_of(doc)
    owner = {e: str(a["id"]) for a in brute.activities_of(doc) for e in (brute.start_of(a), brute.end_of(a))}
    rng = random.Random(str(doc["name"]))
    for _ in range(4):
        agents, orders = rng.choice(comps)
        times = brute.sample_schedule(doc, agents, orders, rng)
        seq = sorted(times, key=lambda e: (times[e], e != epoch))
        hist = {e: (float(times[e]), agents[owner[e]] if e in owner else None) for e in seq[: rng.randrange(1, len(seq) + 1)]}
        pins = [(epoch, e, t, t) for e, (t, _) in hist.items() if e != epoch]

        def allows(a: dict[str, str], o: dict[str, tuple[str, ...]], pins: list[Any] = pins) -> bool:
            cons = brute.component_constraints(doc, a, o) + pins
            return brute._apsp(events, cons, brute._scale(cons, 2**20)) is not None

        agree = {
            _key(a, o)
            for a, o in comps
            if all(owner.get(e) is None or a[owner[e]] == who for e, (_, who) in hist.items()) and allows(a, o)
        }
        assert _key(agents, orders) in agree
        got = agreeing_components(plan, hist, len(comps) + 1, seed=3).components
        assert sorted(_key(c.agents, c.orders) for c in got) == sorted(agree)
        for c in got:
            mine, theirs = sorted(c.network), base[_key(c.agents, c.orders)]
            assert [(u, v) for u, v, _ in mine] == [(u, v) for u, v, _ in theirs]
            assert all(abs(a[2] - b[2]) <= 1e-9 for a, b in zip(mine, theirs, strict=True))
        few = agreeing_components(plan, hist, max(1, len(agree) // 2), seed=3).components
        assert len({_key(c.agents, c.orders) for c in few}) == len(few) == max(1, len(agree) // 2)


def test_a_candidate_set_of_none_is_refused() -> None:
    dg = decision_diagram(parse_plan(yaml.safe_load((PLANS / "paper_fig2.yaml").read_text())))
    with pytest.raises(ChaskiError, match="at least one"):
        sampled_components(dg, 0)


@pytest.mark.parametrize(("plan", "n", "seeds"), [("barrett_two_arm.yaml", 300, 3), ("barrett_two_arm_6balls.yaml", 400, 2)])
def test_sampled_candidates_dispatch_to_valid_traces(plan: str, n: int, seeds: int) -> None:
    """Six shared balls (4,902,912 components) dispatch on a few hundred drawn from the diagram."""
    doc = yaml.safe_load((PLANS / plan).read_text())
    dg = decision_diagram(parse_plan(doc))
    comps = sampled_components(dg, n)
    assert comps.assignments_feasible == dg.assignments_feasible  # 16 and 64: every one still open
    table = CandidateTable.from_components(comps)
    assert n == table.K
    for seed in range(seeds):
        run = simulate(table, SimConfig(seed=seed, delay=0.005, jitter=0.005))
        assert run.completed and run.agents_agree, run.reason
        times = {e: t for e, (t, _) in run.trace.events.items()}
        assert not brute.valid_execution(doc, times, dict(run.trace.assignments))


@pytest.mark.parametrize(
    ("family", "seed", "delay", "jitter"), [("paper", 206, 0.005, 0.005), ("three", 244, 0.01, 0.02), ("three", 273, 0.01, 0.02)]
)
def test_a_drawn_set_the_settle_interval_dooms_is_refused_before_the_epoch_not_midway(
    family: str, seed: int, delay: float, jitter: float
) -> None:
    # found by scripts/dispatch_stress.py --grow 1,1 (2026-12-25): the one drawn candidate needs a
    # start within 62.5 ms of the epoch and three claims after it by the deadline; its D-aware
    # window let the start come with the epoch itself, which no claim can do (a start is claimed
    # once the epoch has executed), so it looked completable, the run began, and it died at the
    # start's deadline. The first step from an executed event now costs D too.
    from chaski_core.families import generate
    from chaski_core.trace import check_trace

    doc = generate(family, seed)
    plan = parse_plan(doc)
    comps = sampled_components(decision_diagram(plan), 1)
    table = CandidateTable.from_components(comps)
    config = SimConfig(seed=25, delay=delay, jitter=jitter)
    res = simulate(table, config)
    assert not res.completed and res.trace.events == {}, "refused at start, before anything executes"
    assert res.reason is not None and "the largest D that works is about" in res.reason
    works = float(res.reason.rsplit("about ", 1)[1].split()[0])
    assert 0 < works < config.settle_interval
    ok = simulate(table, SimConfig(seed=25, settle=0.95 * works))
    assert ok.completed and ok.agents_agree, ok.reason
    assert check_trace(plan, ok.trace) == []


def test_one_drawn_candidate_of_three_k4_h1_s441_completes() -> None:
    # the twelfth dead end, found by scripts/dispatch_stress.py --grow 1,2 (2026-12-25); the plain
    # dispatcher on the one candidate drawn failed alike: third's RB1 was promised [18.772, 18.98],
    # and the hand-over give_ball/take_ball, started at 14 with RB4's end and due to end at exactly
    # 19, got no finish window, as its end was taken to come as soon as D after its robot is done
    # (before its own D-aware earliest time, 19); so RB4.end, due at 14, was never claimed
    from chaski_core.families import generate
    from chaski_core.trace import check_trace

    doc = generate("three", 441)
    plan = parse_plan(doc)
    comps = sampled_components(decision_diagram(plan), 1)
    res = simulate(CandidateTable.from_components(comps), SimConfig(seed=33, delay=0.0, jitter=0.0))
    assert res.completed, res.reason
    assert check_trace(plan, res.trace) == []
