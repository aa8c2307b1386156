"""The claim stacks are held once: as the rows of the claim graph's arrays (``paths.ClaimStacks``,
``paths.Edges.of``), on a table and on the tables a move cuts from it, with the values a fresh
computation of each stack gives, byte for byte."""

from __future__ import annotations

import gc
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable, Dispatcher, paths, settle
from chaski_core.dispatch.paths import ClaimStacks, Edges
from chaski_core.dispatch.settle import SettleWindows
from chaski_core.dispatch.state import ExecutionState
from chaski_core.families import generate

ROOT = Path(__file__).resolve().parent.parent
DOCS: dict[str, dict[str, Any]] = {
    "fig2": yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text()),
    "paper-style": generate("paper", 1),
    "random-10": random_plan(10, 2, 3),
}
D = 0.02


def _table(name: str) -> CandidateTable:
    return CandidateTable.from_compiled(ica_map(parse_plan(DOCS[name])))


def _fresh(table: CandidateTable, d: Dispatcher, z: int) -> dict[int, bytes]:
    """Event ``z``'s claim edges computed anew on ``table`` (no cache read): neighbour -> weights' bytes."""
    return {y: w.tobytes() for y, w in SettleWindows(ExecutionState(table, d.config))._claim_edges(z)}


@pytest.mark.parametrize("name", sorted(DOCS))
def test_the_stacks_are_the_rows_of_the_one_claim_graph_and_hold_their_values(name: str) -> None:
    table = _table(name)
    dispatchers = [Dispatcher(table, agent, settle=D) for agent in table.agents]
    for d in dispatchers:
        d.prepare()
    graph = settle._GRAPHS[table][D].edges
    assert all(d.promises._edges()[0] is graph for d in dispatchers)  # the promises read it too
    assert graph.ys.size and graph.w.base is None  # the graph owns its arrays
    reference = _table(name)  # computed anew on a table of its own: nothing shared with the one above
    held = 0
    for z in range(table.n):
        ys, w = table.claim_cache[(D, z)]
        a, b = graph.start[z], graph.start[z + 1]
        # the very memory of the graph's rows, not a copy of them
        assert np.shares_memory(w, graph.w) and np.shares_memory(ys, graph.ys)
        assert w.__array_interface__["data"][0] == graph.w[a:b].__array_interface__["data"][0] and w.shape == (b - a, table.K)
        fresh = _fresh(reference, dispatchers[0], z)
        assert ys.tolist() == sorted(fresh) and [row.tobytes() for row in w] == [fresh[y] for y in ys.tolist()]
        held += w.nbytes
    assert held == graph.w.nbytes  # every stack's weights, each held once


@pytest.mark.parametrize("name", sorted(DOCS))
def test_a_move_cuts_the_stacks_into_one_array_with_the_values_of_the_cut_table(name: str) -> None:
    table = _table(name)
    d = Dispatcher(table, table.agents[0], settle=D)
    d.prepare()
    origin = table.claim_cache.layouts[D]
    rng = np.random.default_rng(5)
    keep = rng.random(table.K) < 0.4
    keep[rng.integers(table.K)] = True
    sub = table.restrict(keep)[0]
    ys_all, w_all, start = sub.claim_cache.layouts[D]
    assert ys_all is origin[0] and w_all.shape == (origin[1].shape[0], int(keep.sum()))  # the neighbours shared
    reference = _table(name)  # the stacks computed anew on a table of its own, then cut (columns are independent)
    ks = np.flatnonzero(keep)
    for z in range(table.n):
        ys, w = sub.claim_cache[(D, z)]
        assert np.shares_memory(w, w_all) and not np.shares_memory(w, origin[1]) and w.flags.c_contiguous
        fresh = {y: row[ks].tobytes() for y, row in SettleWindows(ExecutionState(reference, d.config))._claim_edges(z)}
        assert ys.tolist() == sorted(fresh) and [row.tobytes() for row in w] == [fresh[y] for y in ys.tolist()]
    # a graph over the cut table's stacks is those arrays, not a copy (``Edges.of``)
    edges = Edges.of(sub.n, sub.K, lambda z: sub.claim_cache[(D, z)])
    assert edges.w is w_all and edges.ys is ys_all and np.array_equal(edges.start, start)


def test_a_stack_stored_anew_is_laid_out_anew_and_a_graph_gone_is_rebuilt_without_a_copy() -> None:
    rng = np.random.default_rng(11)
    n, k = 6, 9
    made = {
        z: (np.sort(rng.choice(n, size=z % 3, replace=False)).astype(np.int64), rng.normal(size=(z % 3, k))) for z in range(n)
    }
    cache = ClaimStacks(n)
    for z in range(n - 1):
        cache[(D, z)] = made[z]
        assert D not in cache.layouts  # not every event's stack held yet: as made
    assert cache[(D, 0)][1] is made[0][1]
    cache[(D, n - 1)] = made[n - 1]
    ys_all, w_all, _ = cache.layouts[D]
    want = np.concatenate([made[z][1] for z in range(n)])
    assert w_all.tobytes() == want.tobytes() and ys_all.tolist() == np.concatenate([made[z][0] for z in range(n)]).tolist()
    first = Edges.of(n, k, lambda z: cache[(D, z)])
    assert first.w is w_all and first.ys is ys_all
    # the graph held weakly: once gone, the same stacks give one anew, over the same memory
    gc.collect()  # the graphs of the tests before, gone
    before = len(paths._BUILT)
    del first
    gc.collect()
    assert len(paths._BUILT) == before - 1
    again = Edges.of(n, k, lambda z: cache[(D, z)])
    assert again.w is w_all
    # a stack stored anew (another array): the D laid out anew, the old graph's memory not the stacks'
    changed = (made[4][0], made[4][1] + 1.0)
    cache[(D, 4)] = changed
    assert cache.layouts[D][1] is not w_all
    assert not any(np.shares_memory(cache[(D, z)][1], w_all) for z in range(n) if cache[(D, z)][1].size)
    third = Edges.of(n, k, lambda z: cache[(D, z)])
    assert third is not again and third.w is cache.layouts[D][1]
    want[int(sum(made[z][0].size for z in range(4))) : int(sum(made[z][0].size for z in range(5)))] += 1.0
    assert third.w.tobytes() == want.tobytes()
    # stacks of other arrays (not one pair's rows) are copied into the graph, as ever
    loose = Edges.of(n, k, lambda z: made[z])
    assert (
        not np.shares_memory(loose.w, made[1][1])
        and loose.w.tobytes() == np.concatenate([made[z][1] for z in range(n)]).tobytes()
    )
