"""The compiled distances (``paths.distances``, ``kernels.path_sweeps``) against the numpy sweeps they replaced
(``paths._distances_numpy``), bit for bit: on random graphs with negative weights, negative
cycles, missing edges (+inf) and widths on both sides of the kernel's block and of the numpy
sweeps' row-at-a-time bound; and on every promise that simulated runs ask for, with the numpy
sweeps fed as the promises fed them before (the claim stacks cut to the pending events and the
candidates, ``SettleWindows._d_into``). The kernel is compiled once, for one signature."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable, kernels, paths
from chaski_core.dispatch.common import BoolArray, FloatArray, IntArray
from chaski_core.dispatch.paths import Dist, Edges, _distances_numpy, distances
from chaski_core.dispatch.promises import RobotPromises
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent


def _random_graph(rng: np.random.Generator, n: int, k: int, dense: float) -> dict[int, tuple[IntArray, FloatArray]]:
    """Per event, its neighbours (each once, never itself) and weights [neighbour, candidate]: any sign
    (negative cycles in many columns), decimals and near-ties, +inf where a candidate lacks the edge."""
    out = {}
    for z in range(n):
        ys = np.array([y for y in range(n) if y != z and rng.random() < dense], dtype=np.int64)
        w = np.round(rng.uniform(-2.0, 6.0, size=(ys.size, k)), int(rng.integers(0, 4)))
        w[rng.random(w.shape) < 0.3] = np.inf
        tie = rng.random(w.shape) < 0.1  # a hair either side of the time tolerance
        w[tie] = np.where(rng.random(int(tie.sum())) < 0.5, 1e-6, np.nextafter(1e-6, 2.0))
        out[z] = (ys, w)
    return out


def _numpy(
    graph: dict[int, tuple[IntArray, FloatArray]], x: int, pending: BoolArray, cols: IntArray
) -> tuple[FloatArray, FloatArray]:
    """The numpy sweeps, fed as ``RobotPromises._dist`` fed them: stacks cut to the pending neighbours
    and the columns, and every event's predecessors."""
    n = len(graph)
    into: list[set[int]] = [set() for _ in range(n)]
    for z, (ys, _) in graph.items():
        for y in ys.tolist():
            into[y].add(z)

    def stack(z: int) -> tuple[IntArray, FloatArray]:
        ys, w = graph[z]
        rows = np.flatnonzero(pending[ys])
        return ys[rows], np.take(w[rows], cols, axis=1)

    return _distances_numpy(x, n, cols.size, pending, stack, into)


def _same(a: FloatArray, b: FloatArray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


CASES = [(seed, width) for seed in range(6) for width in (1, 2, 7, 255, 256, 257, 700)]


@pytest.mark.parametrize(("seed", "width"), CASES)
def test_the_kernel_is_the_numpy_sweeps_bit_for_bit(seed: int, width: int) -> None:
    rng = np.random.default_rng(1000 * seed + width)
    n = int(rng.integers(2, 14))
    k = width + int(rng.integers(0, 40))
    graph = _random_graph(rng, n, k, dense=float(rng.uniform(0.2, 0.7)))
    edges = Edges.of(n, k, lambda z: graph[z])
    cycles = 0
    for trial in range(4):
        pending = rng.random(n) < 0.8
        x = int(rng.integers(0, n))
        pending[x] = trial != 3  # once an x already executed: nothing but x itself is reached
        cols = np.sort(rng.choice(k, size=width, replace=False)).astype(np.int64)
        to, fr = distances(x, pending, cols, edges)
        want_to, want_fr = _numpy(graph, x, pending, cols)
        assert _same(to, want_to) and _same(fr, want_fr), (seed, width, trial)
        cycles += int((fr[x] < 0).sum() + (to[x] < 0).sum())  # x on a negative cycle
    if n > 4 and width > 200:
        assert cycles, "no negative cycle drawn: the case is too easy"


def test_the_kernel_is_the_numpy_sweeps_where_they_go_a_row_at_a_time() -> None:
    rng = np.random.default_rng(7)
    n, k = 6, 20_000  # 4 neighbours x 20,000 columns: beyond the numpy sweeps' stacked bound
    graph = _random_graph(rng, n, k, dense=0.8)
    assert max(ys.size for ys, _ in graph.values()) * k > paths._STACKED
    pending = np.ones(n, dtype=bool)
    cols = np.arange(0, k, 3, dtype=np.int64)
    to, fr = distances(2, pending, cols, Edges.of(n, k, lambda z: graph[z]))
    want_to, want_fr = _numpy(graph, 2, pending, cols)
    assert _same(to, want_to) and _same(fr, want_fr)


def test_an_event_with_no_edges_anywhere() -> None:
    n, k = 3, 5
    empty = (np.zeros(0, dtype=np.int64), np.zeros((0, k)))
    to, fr = distances(1, np.ones(n, dtype=bool), np.arange(k, dtype=np.int64), Edges.of(n, k, lambda z: empty))
    want = np.full((n, k), np.inf)
    want[1] = 0.0
    assert _same(to, want) and _same(fr, want)


def _checked_runs(doc: dict[str, Any], seeds: tuple[int, ...]) -> Iterator[tuple[int, int]]:
    """Simulate ``doc`` under ``seeds``, checking every promise's distances against the numpy sweeps
    fed from the current table's claim stacks as before; yields per run the number of columns
    checked and of moves onto cut tables (after which the kernel reads the first table's graph)."""
    table = CandidateTable.from_compiled(ica_map(parse_plan(doc)))
    original = RobotPromises._dist
    checked = [0]

    def dist(self: RobotPromises, x: int, keep: BoolArray) -> tuple[Dist, Dist]:
        to, fr = original(self, x, keep)
        cols = np.flatnonzero(keep)
        if cols.size:
            pending = ~self.state.executed

            def stack(z: int) -> tuple[IntArray, FloatArray]:
                ys, w = self.windows._claim_stack(z)
                rows = np.flatnonzero(pending[ys])
                return ys[rows], np.take(w[rows], cols, axis=1)

            want = _distances_numpy(x, self.state.table.n, cols.size, pending, stack, self.windows._d_into())
            assert _same(to.data, want[0]) and _same(fr.data, want[1]) and np.array_equal(to.cols, cols)
            checked[0] += cols.size
        return to, fr

    RobotPromises._dist = dist  # type: ignore[method-assign]
    try:
        for seed in seeds:
            checked[0] = 0
            result = simulate(table, SimConfig(seed=seed, delay=0.005, jitter=0.005))
            assert result.completed, result.reason
            yield checked[0], sum(s["reroots"] for s in result.stats.values())
    finally:
        RobotPromises._dist = original  # type: ignore[method-assign]


@pytest.mark.parametrize("plan", ["paper_fig2", "three_agents", "either_does_either"])
def test_every_promise_of_simulated_runs_is_the_numpy_sweeps(plan: str) -> None:
    doc = yaml.safe_load((ROOT / "plans" / f"{plan}.yaml").read_text())
    doc.pop("motions", None)
    assert all(cols > 0 for cols, _ in _checked_runs(doc, (1, 2, 3)))


def test_every_promise_of_a_two_arm_run_and_a_loose_n16_run_is_the_numpy_sweeps() -> None:
    # the benches' scenarios: some 10^4 candidates wide before the epoch, hundreds after
    two_arm = yaml.safe_load((ROOT / "plans" / "barrett_two_arm.yaml").read_text())
    two_arm.pop("motions", None)
    ((cols, moves),) = _checked_runs(two_arm, (5,))
    assert cols > 100_000 and moves
    ((cols, moves),) = _checked_runs(random_plan(16, 2, 1), (2,))
    assert cols > 10_000 and moves


def test_the_kernel_is_compiled_once_for_one_signature_and_without_fast_math() -> None:
    kernel: Any = kernels.path_sweeps
    assert kernel is not None  # numba is pinned: the numpy fallback is for images without it
    assert len(kernel.signatures) == 1
    assert not kernel.targetoptions.get("fastmath")
    with pytest.raises(TypeError):  # another type is refused, never compiled during a call
        kernel(0, np.zeros(1, dtype=np.int32), *([None] * 9))


@pytest.mark.parametrize("seed", range(3))
def test_without_numba_the_numpy_sweeps_serve_with_the_same_values(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(77 + seed)
    n, k = 9, 300
    graph = _random_graph(rng, n, k, dense=0.5)
    edges = Edges.of(n, k, lambda z: graph[z])
    pending = rng.random(n) < 0.8
    pending[4] = True
    cols = np.sort(rng.choice(k, size=280, replace=False)).astype(np.int64)
    compiled = distances(4, pending, cols, edges)
    monkeypatch.setattr(kernels, "path_sweeps", None)
    fallback = distances(4, pending, cols, edges)
    assert _same(compiled[0], fallback[0]) and _same(compiled[1], fallback[1])


def test_arguments_outside_the_graph_are_refused_before_the_kernel_reads_them() -> None:
    n, k = 3, 4
    graph = {z: (np.array([(z + 1) % n], dtype=np.int64), np.zeros((1, k))) for z in range(n)}
    edges = Edges.of(n, k, lambda z: graph[z])
    pending = np.ones(n, dtype=bool)
    for x, cols in ((3, np.arange(k)), (-1, np.arange(k)), (0, np.array([0, k])), (0, np.array([-1, 2]))):
        with pytest.raises(ValueError):
            distances(x, pending, cols.astype(np.int64), edges)
    to, fr = distances(0, pending, np.array([1, 3], dtype=np.int64), edges)
    assert fr[:, 0].tolist() == [0.0, 0.0, 0.0] and to.shape == (3, 2)
