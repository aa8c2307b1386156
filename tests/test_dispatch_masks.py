"""The compiled candidate masks (``kernels.free_ranges``: ``CandidateTable.expand`` and ``free_of``, what
``ExecutionState.enabled`` reads) against the numpy passes they replaced, element for element: on
random node sets of real tables (the sentinel above the root, repeated and nested nodes among
them), and on every mask that simulated runs ask for (moves onto cut tables among them), recomputed
on the spot with the numpy passes."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable, kernels
from chaski_core.dispatch import state as state_mod
from chaski_core.dispatch.common import BoolArray, IntArray
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent


def _numpy_expand(t: CandidateTable, nodes: IntArray) -> BoolArray:
    """``expand`` as the numpy passes (two counts, a running sum, a comparison)."""
    diff = np.bincount(t.lo[nodes], minlength=t.K + 1) - np.bincount(t.hi[nodes], minlength=t.K + 1)
    out: BoolArray = np.cumsum(diff[:-1]) > 0
    return out


def _numpy_free_of(t: CandidateTable, blocked: IntArray, act: int, waits: Sequence[int]) -> BoolArray:
    """``free_of`` as ``enabled`` computed it before: below none of ``blocked``, a test per wait."""
    en = ~_numpy_expand(t, blocked) if blocked.size else np.ones(t.K, dtype=bool)
    for b in waits:
        en &= t.prev[act] != b
    return en


def _plan(name: str) -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load((ROOT / "plans" / f"{name}.yaml").read_text())
    doc.pop("motions", None)
    return doc


def test_the_kernel_is_compiled() -> None:
    assert kernels.free_ranges is not None  # numba is pinned: the numpy passes are for images without it


@pytest.mark.parametrize("seed", range(4))
def test_the_masks_are_the_numpy_passes_on_random_node_sets(seed: int) -> None:
    rng = np.random.default_rng(seed)
    t = CandidateTable.from_compiled(ica_map(parse_plan(random_plan(12, 2, seed))))
    acts = len(t.activities)
    some = 0
    for _ in range(200):
        nodes = rng.choice(t.N + 1, size=int(rng.integers(0, 20)))  # repeats, nesting, the sentinel N
        want = _numpy_expand(t, nodes)
        assert np.array_equal(t.expand(nodes), want)
        act = int(rng.integers(0, acts))
        waits = sorted(set(rng.choice(acts, size=int(rng.integers(0, 4))).tolist()))
        got = t.free_of(0, nodes, act, waits)
        assert got.dtype == bool and np.array_equal(got, _numpy_free_of(t, nodes, act, waits))
        some += int(want.any()) + int((~got).any())
    assert some > 50  # the masks were not all empty


def test_without_numba_the_numpy_passes_serve(monkeypatch: pytest.MonkeyPatch) -> None:
    t = CandidateTable.from_compiled(ica_map(parse_plan(random_plan(10, 2, 3))))
    nodes = np.arange(0, t.N, 3, dtype=np.int64)
    compiled = (t.expand(nodes), t.free_of(0, nodes, 1, [0]))
    monkeypatch.setattr(kernels, "free_ranges", None)
    assert np.array_equal(t.expand(nodes), compiled[0]) and np.array_equal(t.free_of(0, nodes, 1, [0]), compiled[1])


def _checked_runs(doc: dict[str, Any], seeds: tuple[int, ...]) -> Iterator[tuple[int, int]]:
    """Simulate ``doc`` under ``seeds``, checking every mask against the numpy passes; yields per run
    the count of masks checked and of moves onto cut tables."""
    table = CandidateTable.from_compiled(ica_map(parse_plan(doc)))
    expand, free_of = CandidateTable.expand, CandidateTable.free_of
    checked = [0]

    def f_expand(self: CandidateTable, nodes: IntArray) -> BoolArray:
        got = expand(self, nodes)
        assert np.array_equal(got, _numpy_expand(self, nodes))
        checked[0] += 1
        return got

    def f_free_of(
        self: CandidateTable, x: int, blocked: IntArray, act: int, waits: Sequence[int], compiled: bool = True
    ) -> BoolArray:
        got = free_of(self, x, blocked, act, waits, compiled)
        assert np.array_equal(got, _numpy_free_of(self, blocked, act, waits))
        checked[0] += 1
        return got

    CandidateTable.expand, CandidateTable.free_of = f_expand, f_free_of  # type: ignore[method-assign]
    try:
        for seed in seeds:
            checked[0] = 0
            result = simulate(table, SimConfig(seed=seed, delay=0.005, jitter=0.005))
            assert result.completed, result.reason
            yield checked[0], sum(s["reroots"] for s in result.stats.values())
    finally:
        CandidateTable.expand, CandidateTable.free_of = expand, free_of  # type: ignore[method-assign]


@pytest.mark.parametrize("plan", ["paper_fig2", "three_agents", "either_does_either"])
def test_every_mask_of_simulated_runs_is_the_numpy_passes(plan: str) -> None:
    assert all(n > 0 for n, _ in _checked_runs(_plan(plan), (1, 2)))


def test_every_mask_of_a_two_arm_run_and_a_loose_n16_run_is_the_numpy_passes() -> None:
    ((n, moves),) = _checked_runs(_plan("barrett_two_arm"), (5,))
    assert n > 100 and moves
    ((n, moves),) = _checked_runs(random_plan(16, 2, 1), (2,))
    assert n > 100 and moves


def test_enabled_takes_the_numpy_passes_below_its_threshold_and_the_same_masks_either_side(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # every mask ``enabled`` asks of a simulated run against the numpy passes computed on the spot,
    # with the path it took: the compiled pass from ``ENABLED_COMPILED_FROM`` blocking nodes on,
    # the numpy passes below; both sides are met, and the runs decide alike with the threshold
    # moved past either end (every call compiled, every call by numpy)
    kernel = kernels.free_ranges
    assert kernel is not None
    free_of = CandidateTable.free_of
    sides: dict[bool, int] = {False: 0, True: 0}
    ran = [0]

    def spy(*args: Any) -> None:
        ran[0] += 1
        kernel(*args)

    def f_free_of(
        self: CandidateTable, x: int, blocked: IntArray, act: int, waits: Sequence[int], compiled: bool = True
    ) -> BoolArray:
        before = ran[0]
        got = free_of(self, x, blocked, act, waits, compiled)
        assert (ran[0] > before) == (blocked.size >= state_mod.ENABLED_COMPILED_FROM) == compiled
        assert np.array_equal(got, _numpy_free_of(self, blocked, act, waits))
        sides[compiled] += 1
        return got

    monkeypatch.setattr(kernels, "free_ranges", spy)
    monkeypatch.setattr(CandidateTable, "free_of", f_free_of)
    cfg = SimConfig(seed=2, delay=0.005, jitter=0.005)
    runs = {}
    for plan in ("three_agents", "either_does_either"):
        runs[plan] = simulate(CandidateTable.from_compiled(ica_map(parse_plan(_plan(plan)))), cfg)
        assert runs[plan].completed
    assert sides[False] > 10 and sides[True] > 10, sides
    monkeypatch.setattr(CandidateTable, "free_of", free_of)
    for threshold in (0, 10**9):
        monkeypatch.setattr(state_mod, "ENABLED_COMPILED_FROM", threshold)
        for plan, want in runs.items():
            got = simulate(CandidateTable.from_compiled(ica_map(parse_plan(_plan(plan)))), cfg)
            assert got.histories == want.histories and got.logs == want.logs and got.stats == want.stats
