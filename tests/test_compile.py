"""ICA-MAP and the component-STN baseline against the brute-force oracle and the plan's semantics."""

from __future__ import annotations

import json
import math
import random
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import brute
import numpy as np
import pytest
import yaml
from dispatch_oracle import random_dispatch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import plans, small_feasible_plans

import chaski_core.compile as compile_mod
from chaski_core import CompiledPlanError, InfeasiblePlanError, component_stns, ica_map, load_compiled, parse_plan
from chaski_core.stn import floyd_warshall

ROOT = Path(__file__).resolve().parent.parent
TWO_ARM: dict[str, Any] = yaml.safe_load((ROOT / "plans" / "barrett_two_arm.yaml").read_text())
FIG2: dict[str, Any] = yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text())

Component = tuple[tuple[tuple[str, str], ...], tuple[tuple[str, tuple[str, ...]], ...]]


def _key(agents: Mapping[str, str], orders: Mapping[str, tuple[str, ...]]) -> Component:
    return tuple(sorted(agents.items())), tuple(sorted((a, tuple(o)) for a, o in orders.items()))


def via_ica_map(doc: dict[str, Any]) -> set[Component]:
    try:
        compiled = ica_map(parse_plan(doc))
    except InfeasiblePlanError:
        return set()
    return {_key(a.agents, y.orders) for a in compiled.assignments for y in a.syncs}


def via_baseline(doc: dict[str, Any]) -> set[Component]:
    try:
        comps = component_stns(parse_plan(doc))
    except InfeasiblePlanError:
        return set()
    return {_key(c.agents, c.orders) for c in comps.components}


def via_brute(doc: dict[str, Any]) -> set[Component]:
    return {_key(a, o) for a, o in brute.feasible_components(doc)}


IMPLEMENTATIONS: dict[str, Callable[[dict[str, Any]], set[Component]]] = {"ica_map": via_ica_map, "component_stn": via_baseline}


@pytest.mark.parametrize("impl", IMPLEMENTATIONS)
def test_fig2_has_5_assignments_and_20_components(impl: str) -> None:
    comps = IMPLEMENTATIONS[impl](FIG2)
    assert len(comps) == 20
    assert len({a for a, _ in comps}) == 5
    assert comps == via_brute(FIG2)


@pytest.mark.parametrize("impl", IMPLEMENTATIONS)
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=plans())
def test_feasible_components_equal_brute_force(impl: str, doc: dict[str, Any]) -> None:
    truth = via_brute(doc)
    got = IMPLEMENTATIONS[impl](doc)
    assert got == truth
    # and the counts the command line reports
    assignments, components = brute.counts(doc)
    if truth:
        plan = parse_plan(doc)
        if impl == "ica_map":
            c = ica_map(plan)
            assert (c.stats.assignments_feasible, c.components_feasible) == (assignments, components)
        else:
            b = component_stns(plan)
            assert (b.assignments_feasible, b.components_feasible) == (assignments, components)


def _component_apsp(doc: dict[str, Any], agents: Mapping[str, str], orders: Mapping[str, tuple[str, ...]]) -> np.ndarray:
    events = brute.events_of(doc)
    ix = {e: i for i, e in enumerate(events)}
    d = np.full((len(events), len(events)), np.inf)
    np.fill_diagonal(d, 0.0)
    for u, v, lo, hi in brute.component_constraints(doc, agents, orders):
        d[ix[u], ix[v]] = min(d[ix[u], ix[v]], hi)
        d[ix[v], ix[u]] = min(d[ix[v], ix[u]], -lo)
    return floyd_warshall(d)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=small_feasible_plans(), seed=st.integers(0, 2**32 - 1))
def test_every_component_network_is_equivalent_and_dispatchable(doc: dict[str, Any], seed: int) -> None:
    """S tightened by L(T_i) and L(T_i, C_y) has the component's solutions and dispatches without dead ends."""
    compiled = ica_map(parse_plan(doc))
    events = compiled.plan.events
    assert list(events) == brute.events_of(doc)
    rng = random.Random(seed)
    for i, a in enumerate(compiled.assignments):
        for j, y in enumerate(a.syncs):
            net = compiled.component_network(i, j)
            truth = _component_apsp(doc, a.agents, y.orders)
            mine = net.copy()
            np.fill_diagonal(mine, 0.0)
            assert np.allclose(floyd_warshall(mine), truth), (a.agents, y.orders)
            for _ in range(5):
                times = random_dispatch(net.tolist(), 0, rng)
                assert times is not None, f"dead end dispatching {dict(a.agents)} {dict(y.orders)}"
                violations = brute.valid_execution(doc, dict(zip(events, times, strict=True)), a.agents)
                assert not violations, violations


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=small_feasible_plans(), seed=st.integers(0, 2**32 - 1))
def test_baseline_networks_dispatch_to_valid_executions(doc: dict[str, Any], seed: int) -> None:
    comps = component_stns(parse_plan(doc))
    events = comps.plan.events
    rng = random.Random(seed)
    n = len(events)
    for c in comps.components:
        w = np.full((n, n), np.inf)
        c.network.apply(w)
        times = random_dispatch(w.tolist(), 0, rng)
        assert times is not None
        assert not brute.valid_execution(doc, dict(zip(events, times, strict=True)), c.agents)


@pytest.mark.parametrize("doc", [FIG2, TWO_ARM], ids=["fig2", "two_arm"])
def test_record_trie_keeps_shared_constraints_once(doc: dict[str, Any]) -> None:
    compiled = ica_map(parse_plan(doc))
    children: dict[int, list[int]] = {}
    for j, node in enumerate(compiled.nodes):
        if j:
            assert 0 <= node.parent < j, "preorder: a parent comes before its children"
            children.setdefault(node.parent, []).append(j)
    for j, kids in children.items():
        assert len(kids) > 1 or j == 0, "chains are merged: an inner node branches"
        shared = set.intersection(*(set(compiled.nodes[c].edges) for c in kids))
        assert not shared, f"constraints common to every child of node {j} belong in it (Figure 5's refactoring)"
    leaves = sorted(y.node for a in compiled.assignments for y in a.syncs)
    assert leaves == sorted(set(range(len(compiled.nodes))) - set(children))
    assert compiled.constraints_compact < component_stns(parse_plan(doc)).constraints


def test_infeasible_relaxation_names_the_cycle() -> None:
    doc = {**FIG2, "constraints": [*FIG2["constraints"], {"from": "a", "to": "b", "max": 5}]}
    assert brute.counts(doc) == (0, 0)
    with pytest.raises(InfeasiblePlanError) as info:
        ica_map(parse_plan(doc))
    cyc = info.value.cycle
    assert cyc is not None and {"a", "b"} <= set(cyc.events)
    assert any("constraints[5]" in r for r in cyc.reasons)
    assert any("RB1 duration" in r for r in cyc.reasons)


def test_infeasible_synchronization_is_reported() -> None:
    doc = {**FIG2, "constraints": [{**FIG2["constraints"][0], "max": 15}, *FIG2["constraints"][1:]]}
    assert brute.counts(doc) == (0, 0)
    with pytest.raises(InfeasiblePlanError, match="no task assignment has a feasible synchronization"):
        ica_map(parse_plan(doc))


def test_search_propagates_incrementally(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    real = compile_mod.floyd_warshall

    def counting(d: np.ndarray) -> np.ndarray:
        calls.append(d.shape)
        return real(d)

    monkeypatch.setattr(compile_mod, "floyd_warshall", counting)
    compiled = ica_map(parse_plan(FIG2))
    assert compiled.components_feasible == 20
    assert len(calls) == 1, "only the relaxation may be solved from scratch"
    assert compiled.stats.tightenings > 20


def test_compiled_file_round_trips_and_detects_tampering(tmp_path: Path) -> None:
    compiled = ica_map(parse_plan(FIG2))
    path = tmp_path / "fig2.compiled.json"
    compiled.save(path)
    again = load_compiled(path)
    assert again.content_hash == compiled.content_hash
    assert again.constraints_compact == compiled.constraints_compact
    for i, a in enumerate(compiled.assignments):
        for j in range(len(a.syncs)):
            assert np.array_equal(again.component_network(i, j), compiled.component_network(i, j))
    doc = json.loads(path.read_text())
    edited = next(x for x in doc["nodes"] if x["L"])
    edited["L"][0][2] += 1.0
    path.write_text(json.dumps(doc))
    with pytest.raises(CompiledPlanError, match="hash"):
        load_compiled(path)
    path.write_text("{not json")
    with pytest.raises(CompiledPlanError):
        load_compiled(path)


def test_two_arm_scenario_agrees_with_the_baseline() -> None:
    doc = yaml.safe_load((ROOT / "plans" / "barrett_two_arm.yaml").read_text())
    plan = parse_plan(doc)
    compiled = ica_map(plan)
    base = component_stns(plan)
    assert compiled.components_feasible == base.components_feasible > 1000
    assert compiled.stats.assignments_feasible == base.assignments_feasible == 16
    mine = {_key(a.agents, y.orders) for a in compiled.assignments for y in a.syncs}
    assert mine == {_key(c.agents, c.orders) for c in base.components}
    assert math.isfinite(compiled.constraints_compact)


def test_progress_covers_every_assignment_once() -> None:
    for doc in (FIG2, TWO_ARM):
        plan = parse_plan(doc)
        shares: list[float] = []
        ica_map(plan, progress=shares.append)
        assert math.isclose(sum(shares), plan.assignment_count(), rel_tol=1e-9)


def test_a_compiled_file_with_a_broken_trie_is_refused(tmp_path: Path) -> None:
    compiled = ica_map(parse_plan(FIG2))
    body = compiled.to_json()
    del body["content_hash"]
    for breakage in ("cycle", "leaf"):
        doc = json.loads(json.dumps(body))
        if breakage == "cycle":
            doc["nodes"][1]["parent"] = 5  # a parent after its child: not preorder
        else:
            doc["assignments"][0]["syncs"][0]["node"] = 0  # the root is no leaf
        doc["content_hash"] = compile_mod._hash(doc)
        path = tmp_path / f"{breakage}.json"
        path.write_text(json.dumps(doc))
        with pytest.raises(CompiledPlanError, match=r"trie|tree"):
            load_compiled(path)
