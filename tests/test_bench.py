"""The benchmark's plan generator keeps the paper's recipe; the bench command produces its report."""

from __future__ import annotations

import copy
import itertools
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import brute
import numpy as np
import pytest
import yaml

from chaski_core import bench, parse_plan
from chaski_core.baseline import component_stns
from chaski_core.bench import CATEGORIES, category_of, first_event_latency, random_plan
from chaski_core.compile import ica_map
from chaski_core.diagram import decision_diagram
from chaski_core.dispatch import CandidateTable
from chaski_core.errors import InfeasiblePlanError
from chaski_core.labels import component_stn_bytes
from chaski_core.plan import load_plan
from chaski_core.scenarios import _rigid, component_stn_count, format_scenarios, interchangeable, scenario
from chaski_core.stn import minimal_dispatchable

PLANS = Path(__file__).resolve().parent.parent / "plans"


@pytest.mark.parametrize("agents", [2, 3, 4])
@pytest.mark.parametrize("n", [4, 8, 16])
def test_generator_follows_the_recipe(n: int, agents: int) -> None:
    doc = random_plan(n, agents, seed=7)
    assert doc == random_plan(n, agents, seed=7)  # seeded
    plan = parse_plan(doc)
    assert len(plan.activities) == n and len(plan.agents) == agents
    for act in plan.activities:
        spans = sorted(act.options.values())
        assert len(spans) == agents
        assert all(0 < lo <= hi <= 10 for lo, hi in spans)
        assert all(a[1] < b[0] for a, b in itertools.pairwise(spans)), "intervals must not overlap"
    assert 2 * n <= len(plan.constraints) <= 5 * n + 1  # O(3n)


def test_categories_are_the_papers() -> None:
    assert [c for c, _, _ in CATEGORIES] == ["tight", "moderate", "loose"]
    assert (category_of(1), category_of(500), category_of(501), category_of(1500), category_of(1501), category_of(5000)) == (
        "tight",
        "tight",
        "moderate",
        "moderate",
        "loose",
        "loose",
    )
    assert category_of(5001) is None


def test_first_event_latency_is_measured_on_both_encodings() -> None:
    plan = parse_plan(random_plan(5, 2, seed=1))
    table = CandidateTable.from_compiled(ica_map(plan))
    assert first_event_latency(table, repeats=2) > 0


def test_first_event_latency_times_the_propagation_not_the_prepared_copy(propagations: list[int]) -> None:
    """The paper's measure propagates the epoch through every candidate; the dispatcher's own
    ``prepare`` does that before the epoch, which the measure must not time instead."""
    from chaski_core.bench import _first_dispatcher, prepared_epoch_latency
    from chaski_core.dispatch import Output

    table = CandidateTable.from_compiled(ica_map(parse_plan(random_plan(6, 2, seed=3))))
    propagated = propagations
    prepared_epoch_latency(table, repeats=1)  # the first start prepares the table's caches (propagating)
    prepared = table.after_epoch
    propagated.clear()
    prepared_epoch_latency(table, repeats=1)
    assert table.epoch not in propagated and table.after_epoch is prepared  # that one took the copy
    first_event_latency(table, repeats=1)
    assert propagated.count(table.epoch) == 1  # the measured grant propagated the epoch
    assert table.after_epoch is prepared  # and left the table's prepared state to the others
    # and both reach the same state: the bounds the propagation gives are those prepared
    cold, claim = _first_dispatcher(table, cold=True)
    propagated.clear()
    cold.claims._grant_or_reject(claim, Output())
    assert propagated.count(table.epoch) == 1
    warm, claim = _first_dispatcher(table)
    warm.claims._grant_or_reject(claim, Output())
    for name in ("lb_s", "ub_s", "lb_flat", "ub_flat"):
        assert (getattr(cold.state, name) == getattr(warm.state, name)).all(), name
    assert cold.enabled_windows() == warm.enabled_windows()


def test_bench_command_writes_its_report(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    cmd = [sys.executable, "-m", "chaski_core.cli", "bench", "--sizes", "5", "--plans", "1", "--max-draws", "6"]
    cmd += ["--no-memory", "--json", str(out), "--csv", str(tmp_path / "r.csv"), "--plots", str(tmp_path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert {"cpu", "cores", "python"} <= set(doc["machine"])
    assert {r["category"] for r in doc["rows"]} == {"tight", "moderate", "loose"}
    for row in doc["rows"]:
        assert {"n", "agents", "category", "plans", "drawn"} <= set(row)
        if row["plans"]:
            for key in (
                "constraints_compact",
                "constraints_component_stn",
                "constraints_diagram",
                "bytes_diagram",
                "latency_compact_ms",
                "latency_component_stn_ms",
                "compile_seconds",
            ):
                assert set(row[key]) == {"mean", "sd", "p50", "p99"}
    assert (tmp_path / "fig6_constraints.png").stat().st_size > 1000
    assert (tmp_path / "fig9_latency.png").stat().st_size > 1000
    assert "compact" in proc.stdout


def test_measure_plan_puts_the_diagram_beside_the_trie_recounted_from_its_arcs() -> None:
    """The bench's diagram column: S plus one constraint per flag bit set on an arc, and the bytes of
    S's edges and of every arc (4 indices) and node (3), recounted here from the arcs themselves."""
    for seed in (1, 3):
        plan = parse_plan(random_plan(6, 2, seed=seed), f"r{seed}")
        m = bench.measure_plan(plan, memory=False, repeats=1)
        dg = decision_diagram(plan)
        arcs = [a for node in dg.arcs for a in node]
        bits = sum(bin(a.flags).count("1") for a in arcs)
        assert dg.components_feasible == m.components == ica_map(plan).components_feasible
        assert m.constraints_diagram == len(dg.s) + bits
        assert m.bytes_diagram == 16 * len(dg.s) + 4 * (4 * len(arcs) + 3 * len(dg.arcs))
        row = bench.summarize(6, 2, "any", [m], 1)
        assert row["ratio_constraints_diagram"]["p50"] == m.constraints_component_stn / m.constraints_diagram
        assert "diagram" in bench.format_table([row])


def _doc(name: str) -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load((PLANS / name).read_text())
    return doc


def _twin(doc: dict[str, Any], aid: str) -> dict[str, Any]:
    """``doc`` with a copy of activity ``aid`` (same options, same constraints on its events):
    the two can be swapped, so the plan has a symmetry the count must use."""
    out = copy.deepcopy(doc)
    rename = {f"{aid}.start": f"{aid}b.start", f"{aid}.end": f"{aid}b.end"}
    act = next(a for a in out["activities"] if a["id"] == aid)
    out["activities"].append({**copy.deepcopy(act), "id": f"{aid}b"})
    extra = []
    for c in out["constraints"]:
        if c["from"] in rename or c["to"] in rename:
            extra.append({**c, "from": rename.get(c["from"], c["from"]), "to": rename.get(c["to"], c["to"])})
    out["constraints"] += extra
    return out


def _small_docs() -> list[tuple[str, dict[str, Any]]]:
    docs = [("fig2", _doc("paper_fig2.yaml")), ("three_agents", _doc("three_agents.yaml"))]
    for seed in range(8):
        docs.append((f"random{seed}", random_plan(4, 2, seed=seed)))
        docs.append((f"random{seed}-twins", _twin(_twin(random_plan(3, 2, seed=seed), "A1"), "A3")))
    return docs


@pytest.mark.parametrize(("name", "doc"), _small_docs(), ids=[n for n, _ in _small_docs()])
def test_component_stns_counted_over_the_diagram_equal_the_baseline(name: str, doc: dict[str, Any]) -> None:
    plan = parse_plan(doc)
    try:
        truth = component_stns(plan)
    except InfeasiblePlanError:
        assert brute.counts(doc)[1] == 0
        with pytest.raises(InfeasiblePlanError):  # an infeasible draw: the diagram says so too
            decision_diagram(plan)
        return
    count = component_stn_count(decision_diagram(plan))
    assert count.components == truth.components_feasible == brute.counts(doc)[1]
    assert count.constraints == truth.constraints
    assert count.bytes == component_stn_bytes(truth.constraints, truth.components_feasible)
    if name.endswith("twins") or name == "fig2":
        assert count.symmetry >= 4 and count.canonical * count.symmetry == count.components


def test_interchangeable_activities_are_those_a_swap_maps_onto_the_plan() -> None:
    assert interchangeable(parse_plan(_doc("paper_fig2.yaml"))) == (("RB1", "RB2"), ("RB3", "RB4"))
    doc = _twin(random_plan(4, 2, seed=3), "A2")
    assert interchangeable(parse_plan(doc)) == (("A2", "A2b"),)
    # the same options, but a constraint on one twin only: no longer interchangeable
    doc["constraints"].append({"from": "A2b.end", "to": "e", "min": 1, "max": 99})
    assert interchangeable(parse_plan(doc)) == ()
    # a constraint between the twins themselves is not mapped onto itself by the swap
    doc = _twin(random_plan(4, 2, seed=3), "A2")
    doc["constraints"].append({"from": "A2.end", "to": "A2b.start"})
    assert interchangeable(parse_plan(doc)) == ()


def test_two_arm_component_stns_counted_equal_the_baseline() -> None:
    plan = load_plan(PLANS / "barrett_two_arm.yaml")
    count = component_stn_count(decision_diagram(plan))
    assert count.symmetry == 4 and count.canonical == count.components // 4
    truth = component_stns(plan)
    assert (count.components, count.constraints) == (truth.components_feasible, truth.constraints)


def test_a_swap_of_interchangeable_balls_keeps_the_minimal_dispatchable_edge_count() -> None:
    """What the count rests on where the baseline cannot run: permuting the events of a
    component's APSP by a swap of interchangeable balls (the same network up to names) leaves
    the number of minimal dispatchable edges as it was, for random components of six balls
    without a rigid pair (those are counted member by member, checked on the small plans)."""
    plan = load_plan(PLANS / "barrett_two_arm_6balls.yaml")
    dg = decision_diagram(plan)
    ix = plan.index
    rng = np.random.default_rng(5)
    checked = 0
    for index in rng.integers(0, dg.components_feasible, 20).tolist():
        d = dg.apsp(dg.path(index))
        if _rigid(d):
            continue
        for x, y in (("loc1", "loc5"), ("loc3", "loc6"), ("loc2", "loc1")):
            perm = np.arange(len(plan.events))
            for ev in ("start", "end"):
                a, b = ix[f"{x}.{ev}"], ix[f"{y}.{ev}"]
                perm[a], perm[b] = b, a
            nets = [minimal_dispatchable(m) for m in (d, d[np.ix_(perm, perm)])]
            edges = [int(np.isfinite(m).sum() - np.isfinite(np.diagonal(m)).sum()) for m in nets]
            assert edges[0] == edges[1] > 0
        checked += 1
    assert checked >= 10


def test_scenario_row_puts_the_four_encodings_side_by_side() -> None:
    doc = _doc("paper_fig2.yaml")
    row = scenario(parse_plan(doc), memory=False, repeats=1)
    truth = component_stns(parse_plan(doc))
    assert row["components"] == row["trie"]["components"] == brute.counts(doc)[1]
    stn = row["component_stn"]
    assert stn["constraints"] == stn["constraints_materialized"] == truth.constraints
    assert row["trie"]["constraints"] == ica_map(parse_plan(doc)).constraints_compact
    assert row["labels"]["constraints"] > 0 and row["diagram"]["constraints"] > 0
    assert row["trie"]["latency_ms"] > 0 and stn["latency_ms"] > 0 and row["run"]["completed"]
    text = format_scenarios([row])
    assert f"{truth.constraints:>11}" in text and "skipped" not in text


def test_over_budget_the_trie_and_labels_are_skipped_with_a_message(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    base = [sys.executable, "-m", "chaski_core.cli", "bench", "--scenario", str(PLANS / "paper_fig2.yaml")]
    base += ["--no-memory", "--json", str(out)]
    proc = subprocess.run([*base, "--trie-budget", "19"], capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    (row,) = json.loads(out.read_text())["scenarios"]
    assert row["trie"]["skipped"] == row["labels"]["skipped"] == "skipped: 20 components over budget"
    assert "seconds" not in row["trie"] and "constraints_materialized" not in row["component_stn"]
    assert row["component_stn"]["constraints"] == component_stns(parse_plan(_doc("paper_fig2.yaml"))).constraints
    lines = proc.stdout.splitlines()
    table = [line for line in lines if line.startswith("paper-fig2-four-balls ")]
    assert len(table) == 1 and table[0].count("skipped: 20 components over budget") == 2
    assert "tight" not in proc.stdout  # no random plans unless sizes are asked for
    # at the budget the trie runs
    proc = subprocess.run(
        [*base, "--trie-budget", "20", "--label-budget", "19"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    (row,) = json.loads(out.read_text())["scenarios"]
    assert row["trie"]["components"] == 20 and row["labels"]["skipped"] == "skipped: 20 components over budget"
