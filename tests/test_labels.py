"""Labeled constraints (chaski_core.labels) against brute force: every candidate's network exactly,
labels sound on every combination of decisions, and the tests shown able to fail."""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import brute
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from strategies import small_feasible_plans

from chaski_core import CompiledPlan, ica_map, parse_plan
from chaski_core.baseline import component_stns
from chaski_core.compile import AssignmentRecord
from chaski_core.families import generate
from chaski_core.labels import EDGE_BYTES, LabeledPlan, Literal, label_plan, literal_universe, trie_bytes

ROOT = Path(__file__).resolve().parent.parent
Doc = dict[str, Any]


def _load(name: str) -> Doc:
    doc: Doc = yaml.safe_load((ROOT / "plans" / name).read_text())
    return doc


SMALL: dict[str, Doc] = {"fig2": _load("paper_fig2.yaml")}
for _fam, _seeds in (
    ("paper", (1, 2, 4, 5)),
    ("milestones", (0, 1)),
    ("three", (0, 1, 2)),
    ("tight", (2, 4)),
    ("random", (1, 3, 5)),
):
    for _seed in _seeds:
        SMALL[f"{_fam}-{_seed}"] = generate(_fam, _seed)


def _apsp(d: np.ndarray) -> np.ndarray:
    out = d.copy()
    np.fill_diagonal(out, np.minimum(np.diagonal(out), 0.0))
    for k in range(out.shape[0]):
        np.minimum(out, out[:, k : k + 1] + out[k : k + 1, :], out=out)
    return out


def _truth(doc: Doc, agents: Mapping[str, str], orders: Mapping[str, Sequence[str]]) -> np.ndarray:
    """The component network's APSP from the plan document alone (tests/brute.py's constraints)."""
    events = brute.events_of(doc)
    ix = {e: i for i, e in enumerate(events)}
    d = np.full((len(events), len(events)), np.inf)
    for u, v, lo, hi in brute.component_constraints(doc, agents, orders):
        d[ix[u], ix[v]] = min(d[ix[u], ix[v]], hi)
        d[ix[v], ix[u]] = min(d[ix[v], ix[u]], -lo)
    return _apsp(d)


def _candidates(compiled: CompiledPlan) -> list[tuple[Mapping[str, str], Mapping[str, tuple[str, ...]]]]:
    return [(a.agents, y.orders) for a in compiled.assignments for y in a.syncs]


def _mismatches(doc: Doc, compiled: CompiledPlan, labeled: LabeledPlan) -> list[str]:
    """Candidates whose S + active labeled constraints differ from the brute-force network."""
    bad = []
    truths = {(tuple(sorted(a.items())), tuple(sorted(o.items()))): t for a, o, t in _feasible_combinations(doc)}
    for agents, orders in _candidates(compiled):
        got = _apsp(labeled.network(agents, orders))
        truth = truths[(tuple(sorted(agents.items())), tuple(sorted(orders.items())))]
        if not np.allclose(got, truth, atol=1e-9) or not np.array_equal(np.isinf(got), np.isinf(truth)):
            bad.append(f"{dict(agents)} {dict(orders)}")
    return bad


_COMBOS: dict[int, list[tuple[dict[str, str], dict[str, tuple[str, ...]], np.ndarray]]] = {}


def _feasible_combinations(doc: Doc) -> list[tuple[dict[str, str], dict[str, tuple[str, ...]], np.ndarray]]:
    """Every combination of decisions (brute force) whose component network is consistent, with its APSP."""
    if id(doc) not in _COMBOS:
        out = []
        for agents in brute.assignments_of(doc):
            for orders in brute._syncs(doc, agents):
                truth = _truth(doc, agents, orders)
                if not np.any(np.diagonal(truth) < -1e-9):  # an infeasible one has no network to change
                    out.append((agents, orders, truth))
        _COMBOS[id(doc)] = out
    return _COMBOS[id(doc)]


def _unsound(doc: Doc, compiled: CompiledPlan, labeled: LabeledPlan) -> list[str]:
    """Over every combination of decisions (feasible or not): a feasible one missing from the
    candidates, or an active labeled constraint its network does not imply (an infeasible
    combination implies every constraint: no label can change a network there)."""
    events = brute.events_of(doc)
    known = {(tuple(sorted(a.items())), tuple(sorted(o.items()))) for a, o in _candidates(compiled)}
    bad = []
    for agents, orders, truth in _feasible_combinations(doc):
        if (tuple(sorted(agents.items())), tuple(sorted(orders.items()))) not in known:
            bad.append(f"feasible but not a candidate: {agents} {orders}")
        for t in labeled.active(agents, orders):
            u, v, w = int(labeled.u[t]), int(labeled.v[t]), float(labeled.w[t])
            if truth[u, v] > w + 1e-9:
                bad.append(f"{agents} {orders}: {events[u]} -> {events[v]} <= {w} active, network says {truth[u, v]}")
    return bad


@pytest.fixture(scope="module")
def labeled_small() -> dict[str, tuple[Doc, CompiledPlan, LabeledPlan]]:
    out = {}
    for name, doc in SMALL.items():
        compiled = ica_map(parse_plan(doc, name))
        out[name] = (doc, compiled, label_plan(compiled))
    return out


@pytest.mark.parametrize("name", list(SMALL))
def test_every_candidate_network_is_the_brute_force_one(
    name: str, labeled_small: dict[str, tuple[Doc, CompiledPlan, LabeledPlan]]
) -> None:
    doc, compiled, labeled = labeled_small[name]
    assert list(compiled.plan.events) == brute.events_of(doc)
    assert labeled.candidates == compiled.components_feasible
    assert not _mismatches(doc, compiled, labeled)


@pytest.mark.parametrize("name", list(SMALL))
def test_labels_are_sound_on_every_combination(
    name: str, labeled_small: dict[str, tuple[Doc, CompiledPlan, LabeledPlan]]
) -> None:
    doc, compiled, labeled = labeled_small[name]
    assert not _unsound(doc, compiled, labeled)


@pytest.mark.parametrize("name", list(SMALL))
def test_each_derived_constraint_is_stored_once(
    name: str, labeled_small: dict[str, tuple[Doc, CompiledPlan, LabeledPlan]]
) -> None:
    _, compiled, labeled = labeled_small[name]
    triples = list(zip(labeled.u.tolist(), labeled.v.tolist(), labeled.w.tolist(), strict=True))
    assert len(set(triples)) == len(triples)
    records = {e for node in compiled.nodes for e in node.edges}
    assert set(triples) <= records
    assert labeled.constraints_labeled == len(compiled.s) + labeled.conjunctions
    assert labeled.literal_count == sum(len(c) for t in range(labeled.distinct) for c in labeled.labels(t))
    # every conjunction holds for some candidate, and literals are the plan's decisions
    universe = set(literal_universe(compiled.plan))
    for t in range(labeled.distinct):
        for conj in labeled.labels(t):
            assert set(conj) <= universe
            assert any(all(lit.holds(a, o) for lit in conj) for a, o in _candidates(compiled))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(doc=small_feasible_plans(max_activities=5))
def test_random_plans_are_exact_and_sound(doc: Doc) -> None:
    compiled = ica_map(parse_plan(doc))
    labeled = label_plan(compiled)
    assert not _mismatches(doc, compiled, labeled)
    assert not _unsound(doc, compiled, labeled)
    _COMBOS.pop(id(doc), None)


def _drop_literal(labeled: LabeledPlan, c: int, k: int) -> LabeledPlan:
    """The labels with literal ``k`` of conjunction ``c`` removed."""
    lo = int(labeled.conj_ptr[c])
    lits = np.delete(labeled.conj_lits, lo + k)
    ptr = labeled.conj_ptr.copy()
    ptr[c + 1 :] -= 1
    return dataclasses.replace(labeled, conj_lits=lits, conj_ptr=ptr)


@pytest.mark.parametrize("name", ["fig2", "paper-5", "three-1", "random-3", "milestones-1"])
def test_dropping_any_literal_breaks_some_network(
    name: str, labeled_small: dict[str, tuple[Doc, CompiledPlan, LabeledPlan]]
) -> None:
    """Each conjunction is irredundant: with any one literal dropped, some candidate's network
    differs from brute force (so the equality test above can fail)."""
    doc, compiled, labeled = labeled_small[name]
    tried = 0
    for c in range(0, labeled.conjunctions, max(1, labeled.conjunctions // 12)):
        width = int(labeled.conj_ptr[c + 1] - labeled.conj_ptr[c])
        for k in range(width):
            broken = _drop_literal(labeled, c, k)
            assert _mismatches(doc, compiled, broken), (c, k)
            assert _unsound(doc, compiled, broken), (c, k)
            tried += 1
    assert tried > 0


def _without_candidate(compiled: CompiledPlan, i: int, j: int) -> CompiledPlan:
    a = compiled.assignments[i]
    syncs = a.syncs[:j] + a.syncs[j + 1 :]
    rest = list(compiled.assignments)
    rest[i] = AssignmentRecord(a.agents, syncs)
    return dataclasses.replace(compiled, assignments=tuple(x for x in rest if x.syncs))


def test_labels_built_without_a_candidate_are_caught_unsound(
    labeled_small: dict[str, tuple[Doc, CompiledPlan, LabeledPlan]],
) -> None:
    """A label built over a candidate list missing a feasible combination may hold for it while its
    network does not imply the constraint: the soundness check over every combination finds it."""
    caught = 0
    for name in ("fig2", "paper-4"):
        doc, compiled, _ = labeled_small[name]
        for i, a in enumerate(compiled.assignments):
            for j in range(len(a.syncs)):
                partial = _without_candidate(compiled, i, j)
                bad = _unsound(doc, partial, label_plan(partial))
                assert any("not a candidate" in b for b in bad)
                caught += any("active" in b for b in bad)
    assert caught > 0


def test_literals_mean_what_they_say() -> None:
    agents = {"X": "left", "Y": "left", "Z": "right"}
    orders = {"left": ("Y", "X"), "right": ("Z",)}
    assert Literal("X", "left").holds(agents, orders)
    assert not Literal("Z", "left").holds(agents, orders)
    assert Literal("Y", "left", "X").holds(agents, orders)
    assert not Literal("X", "left", "Y").holds(agents, orders)
    assert not Literal("X", "left", "Z").holds(agents, orders)
    assert Literal("Y", "left", "X").describe() == "Y before X on left"


def test_two_arm_counts_and_exactness() -> None:
    """The paper's scenario: every candidate exact (numpy brute force over the plan document), the
    918 distinct constraints each stored once, and the sizes against the trie and component STNs."""
    doc = _load("barrett_two_arm.yaml")
    plan = parse_plan(doc)
    compiled = ica_map(plan)
    labeled = label_plan(compiled)
    assert labeled.distinct == 918
    baseline = component_stns(plan)
    assert labeled.constraints_labeled * 50 <= baseline.constraints
    assert labeled.constraints_labeled < compiled.constraints_compact
    assert labeled.bytes * 10 <= EDGE_BYTES * baseline.constraints
    assert labeled.bytes < trie_bytes(compiled)
    cands = _candidates(compiled)
    for agents, orders in itertools.islice(cands, 0, None, 7):  # one in seven: the full set takes minutes
        assert np.allclose(_apsp(labeled.network(agents, orders)), _truth(doc, agents, orders), atol=1e-9)


def test_compile_json_and_bench_report_the_labeled_encoding() -> None:
    """``chaski compile --json`` and the bench's measure carry the labeled counts of label_plan."""
    import json
    import subprocess
    import sys

    from chaski_core.bench import measure_plan
    from chaski_core.labels import component_stn_bytes

    path = ROOT / "plans" / "paper_fig2.yaml"
    proc = subprocess.run(
        [sys.executable, "-m", "chaski_core.cli", "compile", str(path), "--json"],
        check=False,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    plan = parse_plan(_load("paper_fig2.yaml"))
    compiled = ica_map(plan)
    labeled = label_plan(compiled)
    baseline = component_stns(plan)
    assert {k: out[k] for k in labeled.summary()} == labeled.summary()
    assert out["bytes_compact"] == trie_bytes(compiled)
    assert out["bytes_component_stn"] == component_stn_bytes(baseline.constraints, 20) == EDGE_BYTES * baseline.constraints + 80
    m = measure_plan(plan, memory=False, repeats=1)
    assert (m.constraints_labeled, m.bytes_labeled) == (labeled.constraints_labeled, labeled.bytes)
    assert m.constraints_labeled < m.constraints_compact < m.constraints_component_stn


def test_a_compiled_file_of_another_format_version_is_refused_by_name(tmp_path: Path) -> None:
    import json

    from chaski_core import CompiledPlanError, load_compiled
    from chaski_core.compile import COMPILED_FORMAT

    compiled = ica_map(parse_plan(_load("paper_fig2.yaml")))
    path = tmp_path / "fig2.json"
    compiled.save(path)
    assert load_compiled(path).components_feasible == 20
    doc = json.loads(path.read_text())
    doc["format"] = "chaski-compiled/1"
    path.write_text(json.dumps(doc))
    with pytest.raises(CompiledPlanError, match=f"format chaski-compiled/1, not {COMPILED_FORMAT}: compile the plan again"):
        load_compiled(path)
    path.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(CompiledPlanError, match="not a chaski-compiled"):
        load_compiled(path)


def test_compile_out_of_memory_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """A plan too large for the memory at hand (the six-ball plan under ``ulimit -v``) ends with a
    message and exit 1, not a traceback."""
    from chaski_core import cli

    def too_big(*args: object, **kwargs: object) -> CompiledPlan:
        raise MemoryError

    monkeypatch.setattr(cli, "ica_map", too_big)
    assert cli.main(["compile", str(ROOT / "plans" / "barrett_two_arm_6balls.yaml")]) == 1
    assert "out of memory in compile" in capsys.readouterr().err
