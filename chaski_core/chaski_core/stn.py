"""Simple Temporal Networks as distance graphs.

Convention: ``d[u, v] = w`` is the edge ``u -> v`` of weight ``w``, meaning
``t(v) - t(u) <= w``; ``+inf`` is no edge. A constraint ``lo <= t(v) - t(u) <= hi`` is the
pair of edges ``u -> v`` (``hi``) and ``v -> u`` (``-lo``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .errors import NegativeCycle

__all__ = [
    "EPS",
    "Edge",
    "LabeledEdge",
    "Matrix",
    "add_edge_apsp",
    "distance_matrix",
    "edges_of",
    "find_negative_cycle",
    "floyd_warshall",
    "is_consistent",
    "minimal_dispatchable",
    "simultaneous_groups",
]

#: Tolerance for comparing sums of plan numbers (plans hold decimal seconds).
EPS = 1e-9

Matrix = npt.NDArray[np.float64]
Edge = tuple[int, int, float]


@dataclass(frozen=True)
class LabeledEdge:
    """A distance-graph edge with the reason it exists, for explaining inconsistencies."""

    source: int
    target: int
    weight: float
    reason: str


def distance_matrix(n: int, edges: Iterable[Edge | LabeledEdge]) -> Matrix:
    """The n x n distance matrix of the tightest edge per pair, 0 on the diagonal."""
    d = np.full((n, n), np.inf)
    np.fill_diagonal(d, 0.0)
    for e in edges:
        u, v, w = (e.source, e.target, e.weight) if isinstance(e, LabeledEdge) else e
        d[u, v] = min(d[u, v], w)
    return d


def floyd_warshall(d: Matrix) -> Matrix:
    """All-pairs shortest paths, one vectorized relaxation per pivot: O(n^3) flops, O(n) numpy calls."""
    out = d.copy()
    for k in range(out.shape[0]):
        np.minimum(out, out[:, k : k + 1] + out[k : k + 1, :], out=out)
    return out


def is_consistent(apsp: Matrix) -> bool:
    """An STN is consistent iff its APSP matrix has no negative diagonal entry."""
    return bool(np.all(np.diagonal(apsp) >= -EPS))


def find_negative_cycle(n: int, edges: Sequence[LabeledEdge], names: Sequence[str]) -> NegativeCycle | None:
    """A negative cycle of the graph, by Bellman-Ford from a virtual source; None if consistent."""
    dist = [0.0] * n
    pred: list[LabeledEdge | None] = [None] * n
    last = -1
    for _ in range(n + 1):
        last = -1
        for e in edges:
            if dist[e.source] + e.weight < dist[e.target] - EPS:
                dist[e.target] = dist[e.source] + e.weight
                pred[e.target] = e
                last = e.target
        if last < 0:
            return None
    # `last` was relaxed in round n+1, so walking back n steps lands on the cycle.
    node = last
    for _ in range(n):
        p = pred[node]
        assert p is not None
        node = p.source
    cycle: list[LabeledEdge] = []
    cur = node
    while True:
        p = pred[cur]
        assert p is not None
        cycle.append(p)
        cur = p.source
        if cur == node:
            break
    cycle.reverse()
    return NegativeCycle([names[e.source] for e in cycle], [e.weight for e in cycle], [e.reason for e in cycle])


_GROUPS: dict[bytes, tuple[tuple[int, ...], ...]] = {}


def simultaneous_groups(apsp: Matrix) -> tuple[tuple[int, ...], ...]:
    """Sets of two or more events that every solution executes at the same instant.

    Zero distance both ways is an equivalence (consistency makes it transitive), so each
    event's row of zeros is its whole group. Results are shared between equal patterns.
    """
    zero = (np.abs(apsp) <= EPS) & (np.abs(apsp.T) <= EPS)
    np.fill_diagonal(zero, False)
    key = np.packbits(zero).tobytes() + bytes([zero.shape[0] % 256])
    found = _GROUPS.get(key)
    if found is not None:
        return found
    seen: set[int] = set()
    groups: list[tuple[int, ...]] = []
    for i in np.flatnonzero(zero.any(axis=1)).tolist():
        if i not in seen:
            g = tuple(sorted((i, *np.flatnonzero(zero[i]).tolist())))
            seen.update(g)
            groups.append(g)
    if len(_GROUPS) < 100_000:
        _GROUPS[key] = tuple(groups)
    return tuple(groups)


def minimal_dispatchable(apsp: Matrix) -> Matrix:
    """The minimal dispatchable network of a consistent STN (Muscettola, Morris & Tsamardinos 1998),
    for a dispatcher that treats every edge of weight <= 0 as a precedence.

    Events that must be simultaneous are collapsed first (as Tsamardinos, Muscettola & Morris
    1998 collapse rigid components): each is tied to its group's lowest-numbered event by two
    zero edges, and only that leader keeps edges to the rest. Among leaders, every edge the
    triangle rule dominates is dropped: a positive A->C is upper-dominated by a positive B->C,
    and a non-positive A->C lower-dominated by a non-positive A->B, when d(A,B) + d(B,C) =
    d(A,C); a zero A->C only if B->C is non-positive too, so no precedence is lost. Two edges can
    dominate each other only through a rigid pair B, C; then only B < C may dominate, which
    keeps domination acyclic, so every dropped edge has a kept dominator.
    Returns a matrix with +inf where no edge remains.
    """
    n = apsp.shape[0]
    leader = list(range(n))
    for g in simultaneous_groups(apsp):
        for m in g:
            leader[m] = g[0]
    lead = np.array(sorted(set(leader)), dtype=np.intp)
    d = apsp[np.ix_(lead, lead)]
    k = d.shape[0]
    finite = np.isfinite(d)
    via = d[:, :, None] + d[None, :, :]  # via[A, B, C] = d(A,B) + d(B,C)
    with np.errstate(invalid="ignore"):
        tight = np.abs(via - d[:, None, :]) <= EPS
    tight &= finite[:, None, :]
    idx = np.arange(k)
    tight[idx, idx, :] = False  # B != A
    tight[:, idx, idx] = False  # B != C
    rigid = np.abs(d + d.T) <= EPS
    first = idx[:, None] < idx[None, :]  # [X, Y]: X < Y
    up = tight & (d > 0)[None, :, :] & (d > 0)[:, None, :] & (~rigid | first.T)[:, :, None]  # A,B rigid: B < A
    low = (
        tight
        & (d <= 0)[:, :, None]
        & ((d < 0)[:, None, :] | ((d == 0)[:, None, :] & (d <= 0)[None, :, :]))
        & (~rigid | first)[None, :, :]  # B,C rigid: B < C
    )
    dominated = up.any(axis=1) | low.any(axis=1)
    out = np.full((n, n), np.inf)
    out[np.ix_(lead, lead)] = np.where(dominated | ~finite, np.inf, d)
    for m, ldr in enumerate(leader):
        if m != ldr:
            out[ldr, m] = apsp[ldr, m]
            out[m, ldr] = apsp[m, ldr]
    np.fill_diagonal(out, 0.0)
    return out


def edges_of(w: Matrix) -> list[Edge]:
    """The edges (finite off-diagonal entries) of a distance matrix."""
    mask = np.isfinite(w)
    np.fill_diagonal(mask, False)
    us, vs = np.nonzero(mask)
    return [(int(u), int(v), float(w[u, v])) for u, v in zip(us, vs, strict=True)]


def add_edge_apsp(apsp: Matrix, u: int, v: int, w: float) -> bool:
    """Tighten ``u -> v`` to ``w`` in a consistent APSP matrix, in place, in O(n^2).

    Returns False (leaving the matrix untouched) if the tightening makes the STN inconsistent.
    """
    if w >= apsp[u, v] - EPS:
        return True
    if w + apsp[v, u] < -EPS:
        return False
    np.minimum(apsp, apsp[:, u : u + 1] + w + apsp[v : v + 1, :], out=apsp)
    return True
