"""The promises' distance kernel (``chaski_core.dispatch.paths``): shortest paths over the pending
events, checked against Floyd-Warshall; each column computed from that column alone, bit for bit;
the cache that answers for any of the columns it holds, also on a cut table; and the one claim
graph per set of stacks that the promises and the settle windows share (``Edges.of``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.dispatch import CandidateTable, Dispatcher, paths, settle
from chaski_core.dispatch.paths import Dist, DistCache, Edges, _distances_numpy, distances


def _graph(rng: np.random.Generator, n: int, width: int) -> np.ndarray:
    """Random weights [z, y, column] (inf: no edge) whose columns have no negative cycle: edges
    are potential differences plus a non-negative slack (decimals, as settle intervals give)."""
    pot = rng.uniform(-5, 5, size=(n, width))
    w = pot[None, :, :] - pot[:, None, :] + np.round(rng.uniform(0, 3, size=(n, n, width)), 2)
    w[rng.random((n, n, width)) < 0.4] = np.inf
    for z in range(n):
        w[z, z] = np.inf
    return w


def _kernel(w: np.ndarray, x: int, pending: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The compiled distances, checked bit for bit against the numpy sweeps on the same graph."""
    n = w.shape[0]
    into = [{z for z in range(n) if np.isfinite(w[z, y]).any()} for y in range(n)]

    def stack(z: int) -> tuple[np.ndarray, np.ndarray]:
        ys = np.array([y for y in range(n) if pending[y] and np.isfinite(w[z, y]).any()], dtype=np.int64)
        return ys, w[z][np.ix_(ys, cols)] if ys.size else np.zeros((0, cols.size))

    def full(z: int) -> tuple[np.ndarray, np.ndarray]:
        ys = np.array([y for y in range(n) if np.isfinite(w[z, y]).any()], dtype=np.int64)
        return ys, w[z][ys]

    to, fr = distances(x, pending, cols, Edges.of(n, w.shape[2], full))
    want = _distances_numpy(x, n, cols.size, pending, stack, into)
    assert to.tobytes() == want[0].tobytes() and fr.tobytes() == want[1].tobytes()
    return to, fr


def _floyd(w: np.ndarray, pending: np.ndarray) -> np.ndarray:
    """All-pairs shortest paths [z, y, column] over the pending events only."""
    d = np.where(pending[:, None, None] & pending[None, :, None], w, np.inf)
    n = w.shape[0]
    for k in range(n):
        d = np.minimum(d, d[:, k : k + 1, :] + d[k : k + 1, :, :])
    for z in range(n):
        d[z, z] = np.minimum(d[z, z], 0.0)
    return d


@pytest.mark.parametrize("seed", range(8))
def test_distances_are_the_shortest_paths_over_the_pending_events(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, width = 7, 40
    w = _graph(rng, n, width)
    pending = rng.random(n) < 0.8
    x = int(rng.choice(np.flatnonzero(pending))) if pending.any() else 0
    pending[x] = True
    to, fr = _kernel(w, x, pending, np.arange(width))
    d = _floyd(w, pending)
    for y in range(n):
        want_fr = d[x, y] if pending[y] else np.full(width, np.inf)
        want_to = d[y, x] if pending[y] else np.full(width, np.inf)
        np.testing.assert_allclose(fr[y], want_fr, atol=1e-9)
        np.testing.assert_allclose(to[y], want_to, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_each_column_is_computed_from_that_column_alone(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n, width = 8, 30
    w = _graph(rng, n, width)
    # 0 -> 2 -> 1 beats 0 -> 1 by one ulp in some columns and by a second in others: a kernel that
    # lowered a whole row once some column gained more than the tolerance would couple them
    w[0, 2], w[2, 1] = 1.0, 0.3
    w[0, 1, ::2] = np.nextafter(w[0, 2, ::2] + w[2, 1, ::2], np.inf)
    w[0, 1, 1::2] = w[0, 2, 1::2] + w[2, 1, 1::2] + 1.0
    pending = np.ones(n, dtype=bool)
    pending[rng.integers(1, n)] = False
    every = np.arange(width)
    to, fr = _kernel(w, 0, pending, every)
    for cols in (every[::2], every[5:9], np.array([width - 2])):
        to_c, fr_c = _kernel(w, 0, pending, cols)
        assert np.array_equal(to_c, to[:, cols]) and np.array_equal(fr_c, fr[:, cols])


def test_the_cache_answers_for_any_columns_it_holds_and_on_a_cut_table() -> None:
    rng = np.random.default_rng(5)
    k, n = 50, 4
    full_to, full_fr = rng.normal(size=(n, k)), rng.normal(size=(n, k))
    cache = DistCache(limit=2)
    key = (0.05, 1, b"\x01\x00")
    first = np.arange(0, 30)
    cache.put(key, k, first, full_to[:, first], full_fr[:, first])
    assert cache.get(key, np.arange(25, 35)) is None  # 30-34 not computed yet
    some = np.array([3, 7, 29])
    got = cache.get(key, some)
    assert got is not None and np.array_equal(got[0], full_to[:, some]) and np.array_equal(got[1], full_fr[:, some])
    more = np.arange(20, 45)
    cache.put(key, k, more, full_to[:, more], full_fr[:, more])
    span = np.arange(0, 45)
    got = cache.get(key, span)
    assert got is not None and np.array_equal(got[0], full_to[:, span]) and np.array_equal(got[1], full_fr[:, span])
    ks = np.array([2, 10, 40, 44, 47])  # a cut table keeps these; 47 was never computed
    cut = cache.cut(ks)
    got = cut.get(key, np.array([0, 1, 2, 3]))
    assert got is not None and np.array_equal(got[0], full_to[:, ks[:4]])
    assert cut.get(key, np.array([4])) is None
    assert cut.get((0.05, 2, b"\x01\x00"), np.array([0])) is None
    for other in range(3):  # the oldest entry goes first once the limit is reached
        cache.put((0.05, 9, bytes([other])), k, first, full_to[:, first], full_fr[:, first])
    assert cache.get(key, some) is None


def test_a_dist_reads_as_the_full_array_and_cuts_to_any_candidates() -> None:
    rng = np.random.default_rng(9)
    k, n = 30, 5
    cols = np.sort(rng.choice(k, size=12, replace=False))
    data = rng.normal(size=(n, cols.size))
    full = np.full((n, k), np.inf)
    full[:, cols] = data
    d = Dist(cols, data, k)
    assert np.array_equal(d[3], full[3]) and np.array_equal(d[[0, 4, 2]], full[[0, 4, 2]])
    keep = np.sort(rng.choice(k, size=15, replace=False))
    cut = d.cut(keep)
    assert np.array_equal(cut[[0, 1, 2, 3, 4]], full[:, keep])


def test_the_same_stacks_give_the_one_graph_while_it_is_in_use() -> None:
    # ``Edges.of`` returns the graph it built from the very same arrays (the parts that ask for one
    # table's claim graph under one D share it); other arrays, even equal ones, are built anew, and
    # the graph goes when its users drop it (the entry holds it weakly)
    rng = np.random.default_rng(3)
    n, k = 5, 7
    stacks = {z: (np.array([(z + 1) % n], dtype=np.int64), rng.uniform(-1, 1, size=(1, k))) for z in range(n)}
    first = Edges.of(n, k, lambda z: stacks[z])
    assert Edges.of(n, k, lambda z: stacks[z]) is first
    want = np.concatenate([stacks[z][1] for z in range(n)])
    assert first.w.tobytes() == want.tobytes() and first.ys.tolist() == [1, 2, 3, 4, 0]
    copies = {z: (ys.copy(), w.copy()) for z, (ys, w) in stacks.items()}
    other = Edges.of(n, k, lambda z: copies[z])
    assert other is not first and other.w.tobytes() == first.w.tobytes()
    stacks[2] = (stacks[2][0], stacks[2][1] + 1.0)  # one stack replaced: another graph
    third = Edges.of(n, k, lambda z: stacks[z])
    assert third is not first and not np.array_equal(third.w, first.w)
    before = len(paths._BUILT)
    del first, other, third
    assert len(paths._BUILT) == before - 3


def test_the_settle_windows_and_the_promises_read_one_claim_graph() -> None:
    # the propagation's claim graph (``settle.ClaimGraph``) and the promises' distances'
    # (``RobotPromises._edges``) are one ``Edges`` per table and D, not a copy each
    doc = yaml.safe_load((Path(__file__).resolve().parent.parent / "plans" / "paper_fig2.yaml").read_text())
    table = CandidateTable.from_compiled(ica_map(parse_plan(doc)))
    dispatchers = [Dispatcher(table, agent, settle=0.02) for agent in table.agents]
    for d in dispatchers:
        d.prepare()
    graph = settle._GRAPHS[table][0.02]
    for d in dispatchers:
        edges, ks = d.promises._edges()
        assert edges is graph.edges and ks is None
    want = Edges._build(table.n, table.K, [dispatchers[0].windows._claim_stack(z) for z in range(table.n)])
    assert graph.edges.w.tobytes() == want.w.tobytes() and graph.edges.ys.tobytes() == want.ys.tobytes()
