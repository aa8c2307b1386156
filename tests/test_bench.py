"""The benchmark's plan generator keeps the paper's recipe; the bench command produces its report."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import brute
import pytest
import yaml

from chaski_core import bench, parse_plan
from chaski_core.bench import CATEGORIES, category_of, first_event_latency, random_plan
from chaski_core.compile import ica_map
from chaski_core.dispatch import CandidateTable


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
                "latency_compact_ms",
                "latency_component_stn_ms",
                "compile_seconds",
            ):
                assert set(row[key]) == {"mean", "sd", "p50", "p99"}
    assert (tmp_path / "fig6_constraints.png").stat().st_size > 1000
    assert (tmp_path / "fig9_latency.png").stat().st_size > 1000
    assert "compact" in proc.stdout


def test_scenario_counts_the_components_with_the_diagram_too() -> None:
    doc = yaml.safe_load((Path(__file__).resolve().parent.parent / "plans" / "paper_fig2.yaml").read_text())
    sc = bench.scenario(parse_plan(doc), memory=False)
    assert sc["diagram_components"] == sc["components"] == brute.counts(doc)[1]
    assert 0 < sc["diagram_nodes"] < sc["components"] and sc["diagram_seconds"] >= 0
