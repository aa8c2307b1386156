"""The STN engine against plain-Python shortest paths and a textbook dispatcher."""

from __future__ import annotations

import math
import random

import numpy as np
from dispatch_oracle import random_dispatch
from hypothesis import given, settings
from hypothesis import strategies as st

from chaski_core.stn import (
    LabeledEdge,
    add_edge_apsp,
    distance_matrix,
    find_negative_cycle,
    floyd_warshall,
    is_consistent,
    minimal_dispatchable,
)

Edges = list[tuple[int, int, float]]


def bellman_ford_all(n: int, edges: Edges) -> list[list[float]] | None:
    """All-pairs shortest paths by n Bellman-Ford runs; None on a negative cycle."""
    out = []
    for src in range(n):
        dist = [math.inf] * n
        dist[src] = 0.0
        for _ in range(n - 1):
            for u, v, w in edges:
                dist[v] = min(dist[v], dist[u] + w)
        if any(dist[u] + w < dist[v] - 1e-9 for u, v, w in edges):
            return None
        out.append(dist)
    return out


@st.composite
def graphs(draw: st.DrawFn, max_n: int = 7) -> tuple[int, Edges]:
    n = draw(st.integers(2, max_n))
    k = draw(st.integers(1, 3 * n))
    edges = []
    for _ in range(k):
        u = draw(st.integers(0, n - 1))
        v = draw(st.integers(0, n - 1).filter(lambda x, u=u: x != u))
        edges.append((u, v, float(draw(st.integers(-6, 12)))))
    return n, edges


@st.composite
def consistent_stns(draw: st.DrawFn, max_n: int = 8) -> tuple[int, Edges]:
    """Constraints built around a hidden schedule, so always consistent; some zero-width (rigid)."""
    n = draw(st.integers(2, max_n))
    times = [0, *draw(st.lists(st.integers(0, 20), min_size=n - 1, max_size=n - 1))]
    edges: Edges = [(i, 0, 0.0) for i in range(1, n)]
    for _ in range(draw(st.integers(1, 3 * n))):
        u = draw(st.integers(0, n - 1))
        v = draw(st.integers(0, n - 1).filter(lambda x, u=u: x != u))
        gap = times[v] - times[u]
        slack_lo = draw(st.sampled_from([0, 0, 1, 3, None]))
        slack_hi = draw(st.sampled_from([0, 0, 2, 5, None]))
        if slack_hi is not None:
            edges.append((u, v, float(gap + slack_hi)))
        if slack_lo is not None:
            edges.append((v, u, float(-(gap - slack_lo))))
    return n, edges


@settings(max_examples=300, deadline=None)
@given(graphs())
def test_apsp_and_consistency_match_bellman_ford(g: tuple[int, Edges]) -> None:
    n, edges = g
    truth = bellman_ford_all(n, edges)
    d = floyd_warshall(distance_matrix(n, edges))
    assert is_consistent(d) == (truth is not None)
    if truth is not None:
        assert np.allclose(d, np.array(truth))


@settings(max_examples=300, deadline=None)
@given(graphs())
def test_negative_cycle_is_real_and_named(g: tuple[int, Edges]) -> None:
    n, edges = g
    names = [f"ev{i}" for i in range(n)]
    labeled = [LabeledEdge(u, v, w, f"c{k}") for k, (u, v, w) in enumerate(edges)]
    cycle = find_negative_cycle(n, labeled, names)
    if bellman_ford_all(n, edges) is not None:
        assert cycle is None
        return
    assert cycle is not None and cycle.length < 0
    k = len(cycle.events)
    for i in range(k):
        u, v = names.index(cycle.events[i]), names.index(cycle.events[(i + 1) % k])
        reason = cycle.reasons[i]
        assert edges[int(reason[1:])][:2] == (u, v)
        assert edges[int(reason[1:])][2] == cycle.weights[i]
    assert str(cycle).startswith("negative cycle ev")


@settings(max_examples=200, deadline=None)
@given(consistent_stns(), st.data())
def test_incremental_tightening_matches_recomputation(g: tuple[int, Edges], data: st.DataObject) -> None:
    n, edges = g
    d = floyd_warshall(distance_matrix(n, edges))
    for _ in range(4):
        u = data.draw(st.integers(0, n - 1))
        v = data.draw(st.integers(0, n - 1).filter(lambda x, u=u: x != u))
        w = float(data.draw(st.integers(-8, 8)))
        before = d.copy()
        ok = add_edge_apsp(d, u, v, w)
        edges_after = [*edges, (u, v, w)]
        truth = bellman_ford_all(n, edges_after)
        assert ok == (truth is not None)
        if ok:
            assert np.allclose(d, np.array(truth))
            edges = edges_after
        else:
            assert np.array_equal(d, before)


@settings(max_examples=150, deadline=None)
@given(consistent_stns(), st.integers(0, 2**32 - 1))
def test_minimal_dispatchable_is_equivalent_and_dispatchable(g: tuple[int, Edges], seed: int) -> None:
    n, edges = g
    apsp = floyd_warshall(distance_matrix(n, edges))
    net = minimal_dispatchable(apsp)
    # same solutions: its own shortest paths are the original ones
    assert np.allclose(floyd_warshall(net), apsp)
    kept = np.isfinite(net).sum() - n
    assert kept <= np.isfinite(apsp).sum() - n
    rng = random.Random(seed)
    w = np.where(np.eye(n, dtype=bool), np.inf, net).tolist()
    for _ in range(20):
        times = random_dispatch(w, 0, rng)
        assert times is not None, "dispatcher dead end on the minimal network"
        for u, v, wt in edges:
            assert times[v] - times[u] <= wt + 1e-6


def test_minimal_network_of_a_chain_drops_implied_edges() -> None:
    # 0 -> 1 -> 2 with [1, 2] each: the APSP has 0 -> 2 edges that the chain implies.
    edges = [(0, 1, 2.0), (1, 0, -1.0), (1, 2, 2.0), (2, 1, -1.0)]
    net = minimal_dispatchable(floyd_warshall(distance_matrix(3, edges)))
    assert math.isinf(net[0, 2]) and math.isinf(net[2, 0])
    assert net[0, 1] == 2 and net[1, 0] == -1 and net[1, 2] == 2 and net[2, 1] == -1
