"""The frontier's deadlines (``ExecutionState._deadlines``: per frontier event, the live candidates
where it is enabled and its deadline there, read on those candidates alone while few are alive)
against the full computation over every candidate (the enabled mask and the whole window), bit
for bit, at every state that simulated runs ask about (moves onto cut tables among them)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable
from chaski_core.dispatch.common import FloatArray, IntArray
from chaski_core.dispatch.state import ExecutionState
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent


def _full(state: ExecutionState) -> tuple[float, list[tuple[int, IntArray, FloatArray]]]:
    """The deadlines over every candidate: a fresh window per event (the folds from the slots anew)."""
    t = state.table
    rows = []
    soonest = np.inf
    for x in state.frontier():
        m = state.enabled(x, t.partners[x]) & state.alive
        lo = t.ub_of[x].fold(state.ub_flat, np.minimum, np.inf)
        ub = np.minimum(state.ub_s[x], lo[t.ub_of[x].cand])
        if m.any():
            rows.append((x, np.flatnonzero(m), ub[m]))
            soonest = min(soonest, float(ub[m].min()))
    return soonest, rows


def _checked_runs(doc: dict[str, Any], seeds: tuple[int, ...]) -> Iterator[tuple[int, int]]:
    """Simulate ``doc`` under ``seeds`` checking every computation of the deadlines; yields per run
    how many were read on few candidates and the count of moves onto cut tables."""
    table = CandidateTable.from_compiled(ica_map(parse_plan(doc)))
    inner = ExecutionState._deadlines
    few = [0]

    def checked(self: ExecutionState) -> tuple[float, list[tuple[int, IntArray, FloatArray]]]:
        fresh = self._deadline_cache is None or self._deadline_cache[0] != self.version
        got = inner(self)
        if fresh:
            want = _full(self)
            assert got[0] == want[0] and len(got[1]) == len(want[1])
            for (x, idx, ub), (y, jdx, vb) in zip(got[1], want[1], strict=True):
                assert x == y and np.array_equal(idx, jdx) and ub.tobytes() == vb.tobytes()
            few[0] += 2 * int(self.alive.sum()) < self.table.K
        return got

    ExecutionState._deadlines = checked  # type: ignore[method-assign]
    try:
        for seed in seeds:
            few[0] = 0
            result = simulate(table, SimConfig(seed=seed, delay=0.005, jitter=0.005))
            assert result.completed, result.reason
            yield few[0], sum(s["reroots"] for s in result.stats.values())
    finally:
        ExecutionState._deadlines = inner  # type: ignore[method-assign]


def _plan(name: str) -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load((ROOT / "plans" / f"{name}.yaml").read_text())
    doc.pop("motions", None)
    return doc


@pytest.mark.parametrize("plan", ["paper_fig2", "three_agents", "either_does_either"])
def test_the_deadlines_of_simulated_runs_are_the_full_computation(plan: str) -> None:
    for _ in _checked_runs(_plan(plan), (1, 2)):
        pass


def test_the_deadlines_of_a_two_arm_run_and_a_loose_n16_run_are_the_full_computation() -> None:
    ((few, moves),) = _checked_runs(_plan("barrett_two_arm"), (5,))
    assert few and moves  # some read on the few live candidates, and the runs moved onto cut tables
    ((few, moves),) = _checked_runs(random_plan(16, 2, 1), (2,))
    assert few and moves
