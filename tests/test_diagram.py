"""The decision diagram against the brute force and against ICA-MAP's trie."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import brute
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from strategies import small_feasible_plans

from chaski_core import ica_map, parse_plan
from chaski_core.compile import TooManyComponents, _search_order, relaxed_edges
from chaski_core.diagram import Diagram, _last_edges, decision_diagram, residual_key
from chaski_core.families import generate
from chaski_core.plan import Activity, Plan, load_plan
from chaski_core.stn import EPS, Matrix, add_edge_apsp, distance_matrix, floyd_warshall

ROOT = Path(__file__).resolve().parent.parent
Doc = dict[str, Any]


def _canon(agents: Mapping[str, str], orders: Mapping[str, Sequence[str]]) -> tuple[Any, ...]:
    return tuple(sorted(agents.items())), tuple(sorted((g, tuple(o)) for g, o in orders.items() if o))


def _brute_apsp(doc: Doc, agents: Mapping[str, str], orders: Mapping[str, tuple[str, ...]]) -> Matrix:
    events = brute.events_of(doc)
    ix = {e: i for i, e in enumerate(events)}
    d = np.full((len(events), len(events)), np.inf)
    np.fill_diagonal(d, 0.0)
    for u, v, lo, hi in brute.component_constraints(doc, agents, orders):
        d[ix[u], ix[v]] = min(d[ix[u], ix[v]], hi)
        d[ix[v], ix[u]] = min(d[ix[v], ix[u]], -lo)
    return floyd_warshall(d)


def _check_against_brute(doc: Doc, dg: Diagram) -> None:
    truth = brute.feasible_components(doc)
    assignments, components = brute.counts(doc)
    assert dg.components_feasible == components
    assert dg.assignments_feasible == assignments
    paths = list(dg.paths())
    assert len(paths) == components
    got = {_canon(*dg.decode(p)): p for p in paths}
    assert set(got) == {_canon(a, o) for a, o in truth}  # and no path twice
    assert list(dg.plan.events) == brute.events_of(doc)
    for a, o in truth:
        assert np.allclose(dg.apsp(got[_canon(a, o)]), _brute_apsp(doc, a, o)), (a, o)


def _check_against_trie(dg: Diagram) -> None:
    """Same candidates as ICA-MAP, and replaying a path rebuilds the trie's network exactly."""
    trie = ica_map(dg.plan)
    assert (trie.stats.assignments_feasible, trie.components_feasible) == (dg.assignments_feasible, dg.components_feasible)
    mine = {_canon(*dg.decode(p)): p for p in dg.paths()}
    for i, a in enumerate(trie.assignments):
        for j, y in enumerate(a.syncs):
            path = mine.pop(_canon(a.agents, y.orders))
            assert np.array_equal(dg.dispatchable(path), trie.component_network(i, j))
            assert dg.simultaneous(path) == y.simultaneous
    assert not mine


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=small_feasible_plans(max_activities=5))
def test_paths_are_the_feasible_components(doc: Doc) -> None:
    dg = decision_diagram(parse_plan(doc))
    _check_against_brute(doc, dg)
    _check_against_trie(dg)


@pytest.mark.parametrize(("family", "seed"), [("paper", 1), ("paper", 4), ("three", 2), ("milestones", 3), ("tight", 5)])
def test_family_plans_agree_with_brute_force_and_trie(family: str, seed: int) -> None:
    doc = generate(family, seed)
    plan = parse_plan(doc)
    if plan.assignment_count() > 64 or len(plan.activities) > 7:
        pytest.skip("too large for the brute force in a unit test")
    dg = decision_diagram(plan)
    _check_against_brute(doc, dg)
    _check_against_trie(dg)


def test_two_arm_counts_and_sharing() -> None:
    """The counts ICA-MAP and the component-STN baseline agree on (tests/test_compile.py), from
    a diagram far smaller than the components; ranked access agrees with the enumeration."""
    plan = load_plan(ROOT / "plans" / "barrett_two_arm.yaml")
    dg = decision_diagram(plan)
    assert (dg.components_feasible, dg.assignments_feasible) == (31_464, 16)
    assert dg.stats.nodes * 10 < dg.components_feasible  # 2,094 nodes
    wanted = {0: None, 1: None, 12_345: None, 31_463: None}
    seen = 0
    for k, p in enumerate(dg.paths()):
        seen += 1
        if k in wanted:
            wanted[k] = p
    assert seen == 31_464
    for index, p in wanted.items():
        assert dg.path(index) == p
    with pytest.raises(IndexError):
        dg.path(31_464)
    with pytest.raises(TooManyComponents, match="more than 100 nodes"):
        decision_diagram(plan, max_nodes=100)


def test_the_last_level_decides_as_the_full_update() -> None:
    """_last_edges against copying the matrix and adding the edges one by one, on random networks
    where the first edge often implies the second or makes it inconsistent."""
    rng = np.random.default_rng(12)
    n = 5
    seen = {"second implied by the first": 0, "second inconsistent after the first": 0}
    for _ in range(5000):
        t = rng.integers(0, 10, n).astype(float)  # a schedule every constraint allows: consistent
        w = np.where(rng.random((n, n)) < 0.5, t[None, :] - t[:, None] + rng.integers(0, 4, (n, n)), np.inf)
        np.fill_diagonal(w, 0.0)
        d = floyd_warshall(w)
        u1, v1, u2, v2 = (int(x) for x in rng.choice(n, 4, replace=False))
        if rng.random() < 0.5:
            u2, v2 = v1, u1
        edges = [(u1, v1, float(rng.integers(-6, 6))), (u2, v2, float(rng.integers(-6, 6)))]
        truth: int | None = 0
        full = d.copy()
        for i, (u, v, x) in enumerate(edges):
            if x >= full[u, v] - EPS:
                seen["second implied by the first"] += i == 1 and x < d[u, v] - EPS
                continue
            if not add_edge_apsp(full, u, v, x):
                seen["second inconsistent after the first"] += i == 1 and x + d[v, u] >= -EPS
                truth = None
                break
            assert truth is not None
            truth |= 1 << i
        assert _last_edges(d, [(1 << i, e) for i, e in enumerate(edges)]) == truth
    assert min(seen.values()) >= 5, seen


Below = frozenset[tuple[tuple[str, int, Any], ...]]


def _tree(plan: Plan, absolute: bool = False) -> list[tuple[bytes, Below]]:
    """Every node of the unmemoized search (post-order): its key and what lies below it, each
    decision with what it adds: the edges if ``absolute``, else which of its four constraints
    (duration max, duration min, after the predecessor, before the successor) were not implied."""
    ix = plan.index
    d0 = floyd_warshall(distance_matrix(len(plan.events), relaxed_edges(plan)))
    order = _search_order(plan, d0)
    seqs: dict[str, list[Activity]] = {g: [] for g in plan.agents}
    out: list[tuple[bytes, Below]] = []

    def visit(k: int, d: Matrix) -> Below:
        key = residual_key(plan, order, k, d, seqs)
        if k == len(order):
            out.append((key, frozenset({()})))
            return frozenset({()})
        act, found = order[k], set()
        for agent, (lo, hi) in act.options.items():
            seq = seqs[agent]
            for pos in range(len(seq) + 1):  # every position, as ICA-MAP tries them
                child, edges, bits, ok = d.copy(), [], 0, True
                steps = [(ix[act.start], ix[act.end], hi), (ix[act.end], ix[act.start], -lo)]
                steps.append((ix[act.start], ix[seq[pos - 1].end], 0.0) if pos else None)
                steps.append((ix[seq[pos].start], ix[act.end], 0.0) if pos < len(seq) else None)
                for bit, step in enumerate(steps):
                    if step is None or step[2] >= child[step[0], step[1]] - EPS:
                        continue
                    ok = add_edge_apsp(child, *step)
                    if not ok:
                        break
                    edges.append(step)
                    bits |= 1 << bit
                if ok:
                    seq.insert(pos, act)
                    mine = (agent, pos, tuple(edges) if absolute else bits)
                    found |= {(mine, *rest) for rest in visit(k + 1, child)}
                    del seq[pos]
        out.append((key, frozenset(found)))
        return frozenset(found)

    visit(0, d0.copy())
    return out


@pytest.mark.parametrize("name", ["paper_fig2.yaml", "three_agents.yaml"])
def test_equal_keys_have_equal_subtrees(name: str) -> None:
    """The memo's claim, checked on the plain search tree: one key, one residual subtree."""
    nodes = _tree(load_plan(ROOT / "plans" / name))
    seen: dict[bytes, frozenset[Any]] = {}
    for key, below in nodes:
        assert seen.setdefault(key, below) == below
    assert len(seen) < len(nodes)  # and the key does share on these plans


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=small_feasible_plans(max_activities=5))
def test_paths_carry_what_the_plain_search_adds(doc: Doc) -> None:
    """Each path's decisions and constraints are those of one leaf of the unmemoized search."""
    plan = parse_plan(doc)
    dg = decision_diagram(plan)
    root = _tree(plan, absolute=True)[-1][1]  # post-order: the root last
    assert {tuple((a.agent, a.pos, e) for a, e in zip(p, dg.edges(p), strict=True)) for p in dg.paths()} == root


def test_equal_keys_have_equal_subtrees_on_families() -> None:
    shared = 0
    for family, seed in [("paper", 1), ("paper", 4), ("three", 2), ("milestones", 3)]:
        plan = parse_plan(generate(family, seed))
        if plan.assignment_count() > 256:
            continue
        nodes = _tree(plan)
        seen: dict[bytes, frozenset[Any]] = {}
        for key, below in nodes:
            assert seen.setdefault(key, below) == below, (family, seed)
        shared += len(nodes) - len(seen)
    assert shared > 0
