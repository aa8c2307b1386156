"""ICA-MAP's search memoized into a decision diagram: the feasible components, counted exactly.

This module owns :func:`decision_diagram`, the :class:`Diagram` it returns, and the key that
makes the memo exact (:func:`residual_key`). The search is ICA-MAP's (chaski_core.compile):
activities in the same order, each given an agent and then a place in that agent's sequence.
Two search nodes whose residual subproblems are equal get one diagram node, so a plan's
components are the diagram's root-to-terminal paths and are counted without enumerating them.

Why the key is exact. At a node of depth k, let ``R`` be the remaining activities
``order[k:]``, ``d`` the APSP matrix of S plus every constraint decided so far, and for each
agent ``g`` with an option in ``R`` let its live prefix be its sequence up to and including
the element after the last one that some activity of ``R`` able to go to ``g`` can still
follow (an activity ``r`` cannot follow ``x`` when ``d[r.start, x.end] > EPS`` and
``d[x.end, r.start] < -EPS``: the tightening ``r.start -> x.end <= 0`` is then rejected). The
key is k, the live prefixes, and ``d`` restricted to the events ``E`` of ``R`` and of the live
prefixes. Below the node the search reads nothing else:

1. every constraint it adds joins two events of ``E`` (a duration of ``r``, or ``r`` after
   ``seq[pos - 1]`` and before ``seq[pos]``, where a position past the live prefix puts ``r``
   after an element it cannot follow and is rejected at its first tightening);
2. whether a constraint ``u -> v <= w`` is implied (``w >= d[u, v] - EPS``) or inconsistent
   (``w + d[v, u] < -EPS``) reads ``d`` on ``E`` only, and after adding it the new distances
   within ``E`` are ``min(d[a, b], d[a, u] + w + d[v, b])``, again within ``E``;
3. ``d`` only decreases below a node, so an element that no activity of ``R`` can follow
   stays so for every subset of ``R`` (floating error in the sums is assumed far below EPS,
   as in chaski_core.compile); inserting ``r`` at a live position keeps each child's live
   prefix inside ``prefix[:pos] + [r] + prefix[pos:]``, so the child's key is a function of
   the parent's key and the decision.

By induction from the terminal (k = len(order)), two nodes with one key have the same
decisions below them, each adding the same constraints, and the same feasibility. An arc of
the diagram carries one decision (agent, position) and the constraints it adds that ``d`` did
not imply yet; S plus the arcs of a path has the APSP of that component STN (each dropped
constraint was implied by S and the arcs before it). The network ICA-MAP would derive for a
component (the Dynamic Back-Propagation records) depends on the whole of ``d``, which is never
shared between nodes (bench/diagram_keys.py counts it), so :meth:`Diagram.dispatchable`
replays ICA-MAP's tightenings along one path on demand instead of storing them.

Keys are compared by a 32-byte BLAKE2b digest of their bytes (a collision has probability
below 2**-200 at a billion nodes).
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .compile import CompileStats, EdgeList, _example_cycle, _Network, _no_component_reason, _search_order, relaxed_edges
from .errors import InfeasiblePlanError
from .plan import Activity, Plan
from .stn import (
    EPS,
    Edge,
    Matrix,
    add_edge_apsp,
    distance_matrix,
    edges_of,
    find_negative_cycle,
    floyd_warshall,
    is_consistent,
    minimal_dispatchable,
)

__all__ = ["Arc", "Candidate", "Diagram", "DiagramStats", "decision_diagram", "live_prefix", "residual_key"]

#: (agent of each activity, each agent's order) as in chaski_core.compile's SyncRecord
Candidate = tuple[dict[str, str], dict[str, tuple[str, ...]]]


@dataclass(frozen=True, slots=True)
class Arc:
    """One decision: ``order[k]`` done by ``agent``, at ``pos`` in its sequence; the constraints it adds."""

    agent: str
    pos: int
    edges: tuple[Edge, ...]
    child: int


@dataclass
class DiagramStats:
    """What the memoized search did."""

    nodes: int = 0  # diagram nodes, the terminal included
    arcs: int = 0
    records: int = 0  # constraints stored on arcs
    expanded: int = 0  # search nodes expanded (each diagram node once, dead ends too)
    memo_hits: int = 0
    seconds: float = 0.0


@dataclass
class Diagram:
    """A plan's feasible components as the paths of a layered DAG, with path counts per node."""

    plan: Plan
    s: EdgeList
    order: tuple[Activity, ...]
    arcs: list[tuple[Arc, ...]]  # per node, in post-order (children first): the terminal (none) first, the root last
    counts: list[int]  # paths from each node to the terminal
    root: int
    stats: DiagramStats = field(default_factory=DiagramStats)

    @property
    def components_feasible(self) -> int:
        return self.counts[self.root]

    @property
    def assignments_feasible(self) -> int:
        """Distinct agent strings over all paths: the diagram determinized on agents only."""
        memo: dict[frozenset[int], int] = {}

        def count(states: frozenset[int], depth: int) -> int:
            if depth == len(self.order):
                return 1
            found = memo.get(states)
            if found is None:
                by_agent: dict[str, set[int]] = {}
                for node in states:
                    for arc in self.arcs[node]:
                        by_agent.setdefault(arc.agent, set()).add(arc.child)
                found = sum(count(frozenset(kids), depth + 1) for kids in by_agent.values())
                memo[states] = found
            return found

        return count(frozenset({self.root}), 0)

    def path(self, index: int) -> list[Arc]:
        """The arcs of candidate ``index`` (0 <= index < components_feasible), in depth-first order."""
        if not 0 <= index < self.counts[self.root]:
            raise IndexError(f"candidate {index} of {self.counts[self.root]}")
        out: list[Arc] = []
        node = self.root
        for _ in self.order:
            for arc in self.arcs[node]:
                if index < self.counts[arc.child]:
                    out.append(arc)
                    node = arc.child
                    break
                index -= self.counts[arc.child]
        return out

    def paths(self) -> Iterator[list[Arc]]:
        """Every candidate's arcs, in the order of :meth:`path`."""
        stack: list[tuple[int, list[Arc]]] = [(self.root, [])]
        while stack:
            node, so_far = stack.pop()
            if len(so_far) == len(self.order):
                yield so_far
                continue
            stack.extend((arc.child, [*so_far, arc]) for arc in reversed(self.arcs[node]))

    def decode(self, arcs: Sequence[Arc]) -> Candidate:
        """The (agents, orders) a path decides."""
        agents: dict[str, str] = {}
        seqs: dict[str, list[str]] = {g: [] for g in self.plan.agents}
        for act, arc in zip(self.order, arcs, strict=True):
            agents[act.id] = arc.agent
            seqs[arc.agent].insert(arc.pos, act.id)
        return {a.id: agents[a.id] for a in self.plan.activities}, {g: tuple(s) for g, s in seqs.items()}

    def candidate(self, index: int) -> Candidate:
        return self.decode(self.path(index))

    def network(self, arcs: Sequence[Arc]) -> Matrix:
        """S plus the constraints along a path, the tightest per pair (its APSP is the component's)."""
        n = len(self.plan.events)
        w = np.full((n, n), np.inf)
        self.s.apply(w)
        for arc in arcs:
            for u, v, x in arc.edges:
                w[u, v] = min(w[u, v], x)
        return w

    def apsp(self, arcs: Sequence[Arc]) -> Matrix:
        w = self.network(arcs)
        np.fill_diagonal(w, 0.0)
        return floyd_warshall(w)

    def dispatchable(self, arcs: Sequence[Arc]) -> Matrix:
        """The network ICA-MAP's trie holds for this component (S plus its records), rebuilt by
        replaying ICA-MAP's tightenings along the path."""
        plan, ix = self.plan, self.plan.index
        n = len(plan.events)
        s_w = np.full((n, n), np.inf)
        self.s.apply(s_w)
        net = _Network(floyd_warshall(distance_matrix(n, relaxed_edges(plan))), s_w.tolist(), CompileStats())
        seqs: dict[str, list[Activity]] = {g: [] for g in plan.agents}
        for act, arc in zip(self.order, arcs, strict=True):
            lo, hi = act.options[arc.agent]
            seq = seqs[arc.agent]
            ok = net.tighten(ix[act.start], ix[act.end], hi, []) and net.tighten(ix[act.end], ix[act.start], -lo, [])
            ok = ok and (arc.pos == 0 or net.tighten(ix[act.start], ix[seq[arc.pos - 1].end], 0.0, []))
            ok = ok and (arc.pos == len(seq) or net.tighten(ix[seq[arc.pos].start], ix[act.end], 0.0, []))
            if not ok:  # the diagram only holds consistent paths
                raise InfeasiblePlanError(f"internal: path inconsistent at {act.id} by {arc.agent}")
            seq.insert(arc.pos, act)
        return np.array(net.w)


def live_prefix(
    plan: Plan, order: Sequence[Activity], k: int, d: Matrix, seqs: Mapping[str, Sequence[Activity]]
) -> tuple[tuple[Activity, ...], ...]:
    """At a node of depth ``k`` of the search in ``order``: each agent's live prefix (module docstring)."""
    return tuple(tuple(order[i] for i in p) for p, _ in _Keys(plan, order).live(d, seqs, k))


def residual_key(plan: Plan, order: Sequence[Activity], k: int, d: Matrix, seqs: Mapping[str, Sequence[Activity]]) -> bytes:
    """The digest of the residual subproblem of a node of depth ``k`` of the search in ``order``."""
    return _Keys(plan, order).key(d, seqs, k)[0]


Prefixes = tuple[tuple[tuple[int, ...], bool], ...]  # per agent: order positions of its live prefix, truncated


class _Keys:
    """:func:`residual_key` for every depth of one search order, with what it can precompute.

    At depth k the placed activities are ``order[:k]`` and the remaining ``order[k:]``, the
    same at every node of that depth, so the index arrays of the liveness test are per depth.
    """

    def __init__(self, plan: Plan, order: Sequence[Activity]) -> None:
        ix = plan.index
        self.n = n = len(plan.events)
        self.agents = plan.agents
        self.order = list(order)
        self.at = {x.id: i for i, x in enumerate(order)}
        self.start = [ix[x.start] for x in order]
        self.end = [ix[x.end] for x in order]
        self.take: list[npt.NDArray[np.intp]] = []  # d[r.start, x.end] then d[x.end, r.start], r remaining, x placed
        self.mask: list[npt.NDArray[np.bool_]] = []  # agents x remaining: may the agent do r
        self.has: list[list[bool]] = []
        for k in range(len(order) + 1):
            st = np.array(self.start[k:], dtype=np.intp)
            en = np.array(self.end[:k], dtype=np.intp)
            self.take.append(np.concatenate([(st[:, None] * n + en[None, :]).ravel(), (en[None, :] * n + st[:, None]).ravel()]))
            m = np.array([[g in r.options for r in order[k:]] for g in plan.agents], dtype=np.bool_).reshape(len(plan.agents), -1)
            self.mask.append(m)
            self.has.append([bool(row.any()) for row in m])
        self.rem_events = [
            sorted({e for i in range(k, len(order)) for e in (self.start[i], self.end[i])}) for k in range(len(order) + 1)
        ]
        self.start_bit = [1 << e for e in self.start]
        self.end_bit = [1 << e for e in self.end]
        self.rem_mask = [sum({1 << e for e in events}) for events in self.rem_events]
        self.flat: dict[int, npt.NDArray[np.intp]] = {}  # event set (bits) -> flat indices of its block of d

    def live(self, d: Matrix, seqs: Mapping[str, Sequence[Activity]], k: int) -> Prefixes:
        """Per agent, its sequence up to its first element no remaining activity can follow."""
        r = len(self.order) - k
        if not k or not r:
            return tuple(((), False) for _ in self.agents)
        v = d.take(self.take[k]).reshape(2, r, k)
        # r cannot follow x: r.start -> x.end <= 0 is neither implied nor consistent
        can = (self.mask[k] @ ~((v[0] > EPS) & (v[1] < -EPS))).tolist()
        out: list[tuple[tuple[int, ...], bool]] = []
        for g, follow, has in zip(self.agents, can, self.has[k], strict=True):
            if not has:
                out.append(((), False))
                continue
            prefix: list[int] = []
            cut = False
            for x in seqs[g]:
                i = self.at[x.id]
                prefix.append(i)
                if not follow[i]:
                    cut = True
                    break
            out.append((tuple(prefix), cut))
        return tuple(out)

    def key(self, d: Matrix, seqs: Mapping[str, Sequence[Activity]], k: int) -> tuple[bytes, Prefixes]:
        live = self.live(d, seqs, k)
        # the events the remaining decisions read: their own, each prefix element's start (as a
        # successor) and each followable element's end (as a predecessor)
        events = self.rem_mask[k]
        for prefix, cut in live:
            for i in prefix:
                events |= self.start_bit[i] | self.end_bit[i]
            if cut:
                events &= ~self.end_bit[prefix[-1]]
        flat = self.flat.get(events)
        if flat is None:
            at = np.array([e for e in range(self.n) if events >> e & 1], dtype=np.intp)
            flat = self.flat[events] = (at[:, None] * self.n + at[None, :]).ravel()
        h = hashlib.blake2b(repr((k, live)).encode(), digest_size=32)
        h.update(d.take(flat).tobytes())
        return h.digest(), live


def _last_edges(d: Matrix, edges: Sequence[Edge], own: Sequence[Edge]) -> list[Edge] | None:
    """``own`` plus what adding ``edges`` (at most two) to ``d`` records, or None if inconsistent.

    What ``add`` in :func:`decision_diagram` decides on a copy of ``d``, without the copy or the
    O(n^2) update: the second edge reads two updated entries only, computed here with the same
    floating operations as add_edge_apsp.
    """
    record = list(own)
    first: Edge | None = None
    for u, v, w in edges:
        uv, vu = d[u, v], d[v, u]
        if first is not None:
            a, b, x = first
            uv = min(uv, d[u, a] + x + d[b, v])
            vu = min(vu, d[v, a] + x + d[b, u])
        if w >= uv - EPS:
            continue  # implied
        if w + vu < -EPS:
            return None
        record.append((u, v, w))
        first = (u, v, w)
    return record


def decision_diagram(plan: Plan, max_nodes: int | None = None) -> Diagram:
    """Run ICA-MAP's search memoized on :func:`residual_key`; raise InfeasiblePlanError if no
    component is feasible. With ``max_nodes``, stop (ValueError) past that many expansions."""
    t0 = time.perf_counter()
    stats = DiagramStats()
    n = len(plan.events)
    relaxed = relaxed_edges(plan)
    d0 = floyd_warshall(distance_matrix(n, relaxed))
    if not is_consistent(d0):
        cycle = find_negative_cycle(n, relaxed, plan.events)
        raise InfeasiblePlanError("infeasible: even the relaxed plan (every duration at its hull) is inconsistent", cycle)
    s_w = minimal_dispatchable(d0)
    np.fill_diagonal(s_w, np.inf)
    s = EdgeList(edges_of(s_w))
    ix = plan.index
    order = _search_order(plan, d0)
    arcs: list[tuple[Arc, ...]] = []
    counts: list[int] = []
    memo: dict[bytes, int] = {}  # key -> node, or -1 for a subproblem with no feasible completion
    seqs: dict[str, list[Activity]] = {g: [] for g in plan.agents}
    edges_pool: dict[Edge, Edge] = {}
    records_pool: dict[tuple[Edge, ...], tuple[Edge, ...]] = {}

    def add(d: Matrix, u: int, v: int, w: float, record: list[Edge]) -> bool:
        if w >= d[u, v] - EPS:
            return True  # implied: S and the arcs above already say it
        if not add_edge_apsp(d, u, v, w):
            return False
        edge = (u, v, w)
        record.append(edges_pool.setdefault(edge, edge))  # a few thousand distinct, millions of arcs
        return True

    def orders(act: Activity, seq: Sequence[Activity], pos: int) -> list[Edge]:
        """The agent does seq[pos - 1], then act, then seq[pos]: start-after-end edges of weight 0."""
        out = [(ix[act.start], ix[seq[pos - 1].end], 0.0)] if pos else []
        if pos < len(seq):
            out.append((ix[seq[pos].start], ix[act.end], 0.0))
        return out

    def expand(k: int, d: Matrix, live: Prefixes) -> int:
        stats.expanded += 1
        if max_nodes is not None and stats.expanded > max_nodes:
            raise ValueError(f"{plan.name}: the diagram search expanded more than {max_nodes} nodes")
        if k == len(order):
            return 0
        act = order[k]
        final = k + 1 == len(order)
        out: list[Arc] = []
        total = 0
        for agent, (lo, hi) in act.options.items():
            child = d.copy()
            own: list[Edge] = []
            if not (add(child, ix[act.start], ix[act.end], hi, own) and add(child, ix[act.end], ix[act.start], -lo, own)):
                continue
            seq = seqs[agent]
            prefix = live[plan.agents.index(agent)][0]
            for pos in range(len(prefix) + 1):
                if final:  # the child is the terminal: only consistency and records are wanted
                    pair = _last_edges(child, orders(act, seq, pos), own)
                    if pair is not None:
                        rec = tuple(edges_pool.setdefault(e, e) for e in pair)
                        out.append(Arc(agent, pos, records_pool.setdefault(rec, rec), 0))
                        total += 1
                    continue
                grand = child.copy()
                record = list(own)
                if not all(add(grand, u, v, w, record) for u, v, w in orders(act, seq, pos)):
                    continue
                seq.insert(pos, act)
                key, child_live = keys.key(grand, seqs, k + 1)
                node = memo.get(key)
                if node is None:
                    node = expand(k + 1, grand, child_live)
                    memo[key] = node
                else:
                    stats.memo_hits += 1
                del seq[pos]
                if node >= 0:
                    rec = tuple(record)
                    out.append(Arc(agent, pos, records_pool.setdefault(rec, rec), node))
                    total += counts[node]
        if not out:
            return -1
        arcs.append(tuple(out))
        counts.append(total)
        return len(arcs) - 1

    keys = _Keys(plan, order)
    _, live0 = keys.key(d0, seqs, 0)
    arcs.append(())  # node 0, the terminal (post-order: every node after its children)
    counts.append(1)
    root = expand(0, d0.copy(), live0)
    if root < 0:
        raise InfeasiblePlanError(_no_component_reason(plan, d0), _example_cycle(plan))
    stats.nodes = len(arcs)
    stats.arcs = sum(len(a) for a in arcs)
    stats.records = sum(len(x.edges) for a in arcs for x in a)
    stats.seconds = time.perf_counter() - t0
    return Diagram(plan, s, tuple(order), arcs, counts, root, stats)
