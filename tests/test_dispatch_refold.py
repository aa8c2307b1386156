"""The folds of the record slots kept across executions and folded again below the slots each one
wrote (``ExecutionState._folded``, ``slots.SlotBounds.refold``, compiled) against the numpy fold of the
state's own slots from scratch (``SlotBounds.fold``, and the level-ordered ``fold_ordered`` it read
before), bit for bit: on random slot values with ties of 0.0 and -0.0, NaNs and infinities, and on
every fold, window and window of some columns that simulated runs read (moves onto cut tables,
whose folds are folded anew, among them)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable, kernels
from chaski_core.dispatch import slots as slots_mod
from chaski_core.dispatch.common import FloatArray, IntArray
from chaski_core.dispatch.state import ExecutionState
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent


def _same(a: FloatArray, b: FloatArray) -> bool:
    """The very same float64 values, bit for bit (-0.0 is not 0.0; a NaN matches its own bits)."""
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _numpy_fold(b: Any, flat: FloatArray, lower: bool) -> FloatArray:
    """The numpy fold from scratch (``fold``), checked against the level-ordered one read before."""
    tighter, none = (np.maximum, -np.inf) if lower else (np.minimum, np.inf)
    vals: FloatArray = b.fold(flat, tighter, none)
    ordered = b.fold_ordered(flat, tighter, none)
    assert _same(vals[b.cand], ordered[b.reads])  # what every candidate reads: the same
    return vals


def _plan(name: str) -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load((ROOT / "plans" / f"{name}.yaml").read_text())
    doc.pop("motions", None)
    return doc


def test_the_kernel_is_compiled_and_the_trie_lays_every_subtree_out_as_a_range() -> None:
    assert kernels.refold_slots is not None
    t = CandidateTable.from_compiled(ica_map(parse_plan(random_plan(12, 2, 1))))
    assert all(b.tree() is not None for of in (t.lb_of, t.ub_of) for b in of)


@pytest.mark.parametrize("seed", range(4))
def test_refolds_below_written_slots_are_the_numpy_fold_on_ties_nans_and_infinities(seed: int) -> None:
    rng = np.random.default_rng(seed)
    t = CandidateTable.from_compiled(ica_map(parse_plan(random_plan(12, 2, seed))))
    pool = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 1.5, -1.5, 0.25])
    refolded = 0
    for lower, size, of in ((True, t.n_lb, t.lb_of), (False, t.n_ub, t.ub_of)):
        flat = rng.choice(pool, size=size)
        for b in of:
            m = b.b - b.a
            vals = b.refold(flat, lower, None, ())
            assert _same(vals, _numpy_fold(b, flat, lower))
            if not m:
                continue
            for _ in range(3):  # some slots written anew, then folded again below them alone
                rel = rng.choice(m, size=int(rng.integers(1, max(2, m // 4))))
                flat[b.a + rel] = rng.choice(pool, size=rel.size)
                ranges = b.below(rel.astype(np.int64))
                assert ranges is not None
                vals = b.refold(flat, lower, vals, [ranges])
                assert _same(vals, _numpy_fold(b, flat, lower))
                refolded += 1
    assert refolded > 20


def _checked_runs(doc: dict[str, Any], seeds: tuple[int, ...]) -> Iterator[tuple[int, int]]:
    """Simulate ``doc`` under ``seeds``, checking every fold, window and window of some columns the
    state reads against the numpy fold of its own slots; yields per run the count of folds folded
    again below written slots and of moves onto cut tables."""
    table = CandidateTable.from_compiled(ica_map(parse_plan(doc)))
    folded, window, window_at = ExecutionState._folded, ExecutionState.window, ExecutionState.window_at
    refold = slots_mod.SlotBounds.refold
    again = [0]

    def numpy_window(self: ExecutionState, x: int) -> tuple[FloatArray, FloatArray]:
        t = self.table
        lo = _numpy_fold(t.lb_of[x], self.lb_flat, True)
        hi = _numpy_fold(t.ub_of[x], self.ub_flat, False)
        return np.maximum(self.lb_s[x], lo[t.lb_of[x].cand]), np.minimum(self.ub_s[x], hi[t.ub_of[x].cand])

    def f_refold(self: Any, flat: FloatArray, lower: bool, vals: FloatArray | None, written: Any) -> FloatArray:
        again[0] += vals is not None
        out: FloatArray = refold(self, flat, lower, vals, written)
        return out

    def f_folded(self: ExecutionState, x: int) -> tuple[FloatArray, FloatArray]:
        lo, hi = folded(self, x)
        t = self.table
        assert _same(lo, _numpy_fold(t.lb_of[x], self.lb_flat, True))
        assert _same(hi, _numpy_fold(t.ub_of[x], self.ub_flat, False))
        return lo, hi

    def f_window(self: ExecutionState, x: int) -> tuple[FloatArray, FloatArray]:
        lb, ub = window(self, x)
        want = numpy_window(self, x)
        assert _same(lb, want[0]) and _same(ub, want[1])
        return lb, ub

    def f_window_at(self: ExecutionState, x: int, cols: IntArray) -> tuple[FloatArray, FloatArray]:
        lb, ub = window_at(self, x, cols)
        want = numpy_window(self, x)
        assert _same(lb, want[0][cols]) and _same(ub, want[1][cols])
        return lb, ub

    ExecutionState._folded = f_folded  # type: ignore[method-assign]
    ExecutionState.window, ExecutionState.window_at = f_window, f_window_at  # type: ignore[method-assign]
    slots_mod.SlotBounds.refold = f_refold  # type: ignore[method-assign]
    try:
        for seed in seeds:
            again[0] = 0
            result = simulate(table, SimConfig(seed=seed, delay=0.005, jitter=0.005))
            assert result.completed, result.reason
            yield again[0], sum(s["reroots"] for s in result.stats.values())
    finally:
        ExecutionState._folded = folded  # type: ignore[method-assign]
        ExecutionState.window, ExecutionState.window_at = window, window_at  # type: ignore[method-assign]
        slots_mod.SlotBounds.refold = refold  # type: ignore[method-assign]


@pytest.mark.parametrize("plan", ["paper_fig2", "three_agents", "either_does_either"])
def test_every_fold_of_simulated_runs_is_the_numpy_fold(plan: str) -> None:
    assert all(n > 0 for n, _ in _checked_runs(_plan(plan), (1, 2)))


def test_every_fold_of_a_two_arm_run_and_a_loose_n16_run_is_the_numpy_fold() -> None:
    ((n, moves),) = _checked_runs(_plan("barrett_two_arm"), (5,))
    assert n > 50 and moves
    ((n, moves),) = _checked_runs(random_plan(16, 2, 1), (2,))
    assert n > 50 and moves


def test_without_numba_a_refold_is_the_numpy_fold(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(7)
    t = CandidateTable.from_compiled(ica_map(parse_plan(random_plan(10, 2, 3))))
    b = max(t.ub_of, key=lambda b: b.b - b.a)
    flat = rng.uniform(-5.0, 5.0, size=t.n_ub)
    vals = b.refold(flat, False, None, ())
    rel = np.arange(0, b.b - b.a, 3, dtype=np.int64)
    flat[b.a + rel] -= 1.0
    ranges = b.below(rel)
    assert ranges is not None
    compiled = b.refold(flat, False, vals, [ranges])
    monkeypatch.setattr(kernels, "refold_slots", None)
    assert _same(b.refold(flat, False, vals, [ranges]), compiled) and _same(compiled, _numpy_fold(b, flat, False))
