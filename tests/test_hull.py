"""The exact hull of every event after a partial execution, against the components enumerated one by one.

The truth is tests/brute.py (every assignment and synchronization of the plan's dict, each
component STN decided in exact integer arithmetic): an event's hull is the earliest and latest
time it can take in some feasible component that agrees with the history (the executed events
pinned to their times, each executed activity done by its performer).
"""

from __future__ import annotations

import math
import random
from pathlib import Path
from typing import Any

import brute
import numpy as np
import pytest
import yaml

from chaski_core import families
from chaski_core.baseline import component_stns
from chaski_core.errors import ChaskiError
from chaski_core.hull import HullQuery, exact_windows
from chaski_core.plan import load_plan, parse_plan
from chaski_core.sample import window_witnesses
from chaski_core.stn import add_edge_apsp, floyd_warshall

ROOT = Path(__file__).resolve().parent.parent
Doc = dict[str, Any]
Hist = dict[str, tuple[float, str | None]]


def _docs() -> list[tuple[str, Doc]]:
    out = [(p, yaml.safe_load((ROOT / "plans" / p).read_text())) for p in ("paper_fig2.yaml", "three_agents.yaml")]
    for fam in ("paper", "milestones", "three", "tight", "concurrent", "random"):
        out += [(f"{fam}-{s}", families.generate(fam, s)) for s in (0, 1, 2, 3)]
    return out


def _histories(
    doc: Doc, comps: list[tuple[dict[str, str], dict[str, tuple[str, ...]]]], rng: random.Random, k: int
) -> list[Hist]:
    """Prefixes, in time order, of schedules of random components; some nudged off their component
    (by a dyadic amount, so the truth stays exact) or given the other performer."""
    owner, epoch = brute.owner_of(doc), brute.epoch_of(doc)
    agents = brute.agents_of(doc)
    out: list[Hist] = []
    for _ in range(k):
        agent_of, orders = rng.choice(comps)
        times = brute.sample_schedule(doc, agent_of, orders, rng)
        t0 = rng.choice([0.0, 5.0])
        seq = sorted(times, key=lambda e: (times[e], e != epoch))
        hist: Hist = {e: (times[e] + t0, agent_of[owner[e]] if e in owner else None) for e in seq[: rng.randrange(len(seq) + 1)]}
        if hist and rng.random() < 0.3:
            e = rng.choice(sorted(hist))
            t, who = hist[e]
            if rng.random() < 0.5 or who is None:
                hist[e] = (t + rng.choice([-3.0, -0.5, 0.25, 1.0, 4.0]), who)
            else:
                hist[e] = (t, rng.choice(agents))
        out.append(hist)
    return out


@pytest.mark.parametrize(("name", "doc"), _docs(), ids=[n for n, _ in _docs()])
def test_hull_is_the_brute_force_union_over_the_components_left(name: str, doc: Doc) -> None:
    comps = brute.feasible_components(doc)
    if not comps or len(comps) > 400:
        pytest.skip(f"{name}: {len(comps)} components")
    plan = parse_plan(doc)
    rng = random.Random(name)
    kinds = {"none": 0, "some": 0}
    for hist in _histories(doc, comps, rng, 8):
        truth = brute.hull(doc, comps, hist)
        q = HullQuery(plan, hist)
        assert q.any_component() == (truth is not None), hist
        kinds["some" if truth is not None else "none"] += 1
        if truth is None:
            assert exact_windows(plan, hist) == {}
            continue
        for e in plan.events:
            lo, hi = q.window(e)
            assert lo == pytest.approx(truth[e][0], abs=1e-6), (e, hist)
            assert hi == pytest.approx(truth[e][1], abs=1e-6), (e, hist)
        got = exact_windows(plan, hist)
        assert set(got) == {e for e in plan.events if e not in hist}
        found = q.a_component()  # one of the brute force's components, and it agrees with the history
        assert found is not None
        agents, orders = found[0], {g: o for g, o in found[1].items() if o}
        assert (agents, orders) in [(a, {g: o for g, o in os.items() if o}) for a, os in comps]
        assert brute.hull(doc, [(agents, orders)], hist) is not None
    assert kinds["some"] > 0


@pytest.mark.parametrize(("name", "doc"), _docs(), ids=[n for n, _ in _docs()])
def test_a_sample_is_the_components_that_agree_with_the_history(name: str, doc: Doc) -> None:
    """Asked for more than there are, a sample is every component the brute force finds agreeing
    with the history, once each; asked for fewer, that many distinct ones among them."""
    comps = brute.feasible_components(doc)
    if not comps or len(comps) > 400:
        pytest.skip(f"{name}: {len(comps)} components")
    plan = parse_plan(doc)
    rng = random.Random(f"sample-{name}")

    def norm(agents: dict[str, str], orders: dict[str, tuple[str, ...]]) -> tuple[object, ...]:
        return tuple(sorted(agents.items())), tuple(sorted((g, o) for g, o in orders.items() if o))

    for hist in [{}, *_histories(doc, comps, rng, 6)]:
        agree = {norm(a, o) for a, o in comps if brute.hull(doc, [(a, o)], hist) is not None}
        q = HullQuery(plan, hist)
        every = [norm(*c) for c in q.sample(len(comps) + 3, seed=len(hist))]
        assert len(every) == len(set(every)), hist
        assert set(every) == agree, hist
        if len(agree) > 2:
            few = [norm(*c) for c in q.sample(len(agree) // 2, seed=7)]
            assert len(few) == len(agree) // 2 == len(set(few)) and set(few) <= agree
            assert [norm(*c) for c in HullQuery(plan, hist).sample(len(agree) // 2, seed=7)] == few  # a function of the seed


@pytest.mark.parametrize(("name", "doc"), _docs(), ids=[n for n, _ in _docs()])
def test_the_window_witnesses_hold_every_pending_event_s_exact_window(name: str, doc: Doc) -> None:
    """``sample.window_witnesses``: components the brute force finds agreeing with the history, each
    once, whose union hull is, for every event not executed, the hull over every component left."""
    comps = brute.feasible_components(doc)
    if not comps or len(comps) > 400:
        pytest.skip(f"{name}: {len(comps)} components")
    plan = parse_plan(doc)
    rng = random.Random(f"witness-{name}")
    checked = 0
    for hist in [{}, *_histories(doc, comps, rng, 6)]:
        truth = brute.hull(doc, comps, hist)
        got = window_witnesses(plan, hist).components
        if truth is None:
            assert got == (), hist
            continue
        pending = [e for e in plan.events if e not in hist]
        assert len(got) <= 2 * len(pending)
        if not pending:
            continue  # nothing left to offer
        cands = [(c.agents, {g: tuple(o) for g, o in c.orders.items()}) for c in got]
        keys = [(tuple(sorted(a.items())), tuple(sorted((g, o) for g, o in os.items() if o))) for a, os in cands]
        assert len(keys) == len(set(keys)), hist
        for c in cands:
            assert brute.hull(doc, [c], hist) is not None, (c, hist)  # a component that agrees
        hull = brute.hull(doc, cands, hist)
        assert hull is not None
        for e in pending:
            assert hull[e][0] == pytest.approx(truth[e][0], abs=1e-6), (e, hist)
            assert hull[e][1] == pytest.approx(truth[e][1], abs=1e-6), (e, hist)
        # given windows that components at hand already give: witnesses only past them
        assert window_witnesses(plan, hist, {e: truth[e] for e in pending}).components == (), hist
        narrower = {e: (truth[e][0] + 0.5, truth[e][1] - 0.5) for e in pending}
        more = [(c.agents, {g: tuple(o) for g, o in c.orders.items()}) for c in window_witnesses(plan, hist, narrower).components]
        past = brute.hull(doc, more, hist)
        assert past is not None
        for e in pending:
            assert past[e][0] <= truth[e][0] + 1e-6, (e, hist)
            assert not math.isfinite(truth[e][1]) or past[e][1] >= truth[e][1] - 1e-6, (e, hist)
        checked += 1
    assert checked > 0


def test_a_plan_without_activities_has_one_component_to_sample() -> None:
    doc = {"format": "chaski-plan/1", "name": "idle", "agents": ["a"], "epoch": "s", "events": ["m"], "activities": []}
    doc["constraints"] = [{"from": "s", "to": "m", "min": 0, "max": 5}]
    assert HullQuery(parse_plan(doc), {}).sample(3) == [({}, {"a": ()})]
    assert HullQuery(parse_plan(doc), {"s": (0.0, None), "m": (6.0, None)}).sample(3) == []


def test_the_two_arm_scenario_after_events_of_a_schedule() -> None:
    """31,464 components: prefixes of one schedule, against every component STN the baseline
    enumerates (chaski_core.baseline, itself checked against the brute force in test_compile)."""
    plan = load_plan(ROOT / "plans" / "barrett_two_arm.yaml")
    comps = component_stns(plan).components
    assert len(comps) == 31464
    n, ep = len(plan.events), plan.index[plan.epoch]
    nets = []
    for c in comps:
        w = np.full((n, n), np.inf)
        c.network.apply(w)
        np.fill_diagonal(w, 0.0)
        nets.append((c.agents, floyd_warshall(w)))
    agents, d = nets[12345]
    rng = np.random.default_rng(3)
    times = np.zeros(n)
    lb, ub = -d[:, ep].copy(), d[ep, :].copy()
    for x in sorted(range(n), key=lambda x: -d[x, ep]):  # by earliest time: a schedule in time order
        t = lb[x] + (min(ub[x], lb[x] + 5.0) - lb[x]) * rng.random()
        times[x] = t
        ub, lb = np.minimum(ub, t + d[x, :]), np.maximum(lb, t - d[:, x])
    seq = sorted(range(n), key=lambda x: times[x])
    for j in (2, 7, 13):
        done = seq[:j]
        hist: Hist = {plan.events[x]: (float(times[x]), agents.get(plan.owner[plan.events[x]] or "", None)) for x in done}
        lo, hi = np.full(n, np.inf), np.full(n, -np.inf)
        for who, apsp in nets:
            if any(plan.owner[e] is not None and who[plan.owner[e]] != p for e, (_, p) in hist.items()):
                continue
            dd = apsp.copy()
            if all(add_edge_apsp(dd, ep, x, times[x]) and add_edge_apsp(dd, x, ep, -times[x]) for x in done if x != ep):
                lo, hi = np.minimum(lo, -dd[:, ep]), np.maximum(hi, dd[ep, :])
        q = HullQuery(plan, hist)
        for x, e in enumerate(plan.events):
            assert q.window(e) == pytest.approx((lo[x], hi[x]), abs=1e-6), (e, j)


def test_a_history_with_an_activity_done_by_two_agents_leaves_nothing() -> None:
    doc = yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text())
    plan = parse_plan(doc)
    act = plan.activities[0]
    a, b = list(act.options)[:2]
    q = HullQuery(plan, {plan.epoch: (0.0, None), act.start: (1.0, a), act.end: (9.0, b)})
    assert not q.any_component()
    assert q.latest(act.end) == -math.inf and q.earliest(act.end) == math.inf


def test_unknown_events_are_named() -> None:
    plan = parse_plan(yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text()))
    with pytest.raises(ChaskiError, match="nowhere"):
        HullQuery(plan, {"nowhere": (1.0, None)})
    with pytest.raises(ChaskiError, match="'elsewhere'"):
        HullQuery(plan, {}).latest("elsewhere")
