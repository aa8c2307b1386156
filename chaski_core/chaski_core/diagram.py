"""ICA-MAP's search memoized into a decision diagram: the feasible components, counted exactly.

This module owns :func:`decision_diagram`, the :class:`Diagram` it returns, its file
(chaski-diagram/1: :meth:`Diagram.save`, :func:`load_diagram`), and the key that makes the memo
exact (:func:`residual_key`). The search is ICA-MAP's (chaski_core.compile):
activities in the same order, each given an agent and then a place in that agent's sequence.
Two search nodes whose residual subproblems are equal get one diagram node, so a plan's
components are the diagram's root-to-terminal paths and are counted without enumerating them.

Why the key is exact. At a node of depth k let ``R`` be the remaining activities ``order[k:]``
and ``d`` the APSP matrix of S plus every constraint decided so far. An activity ``r`` cannot
follow ``x`` when ``d[r.start, x.end] > EPS`` and ``d[x.end, r.start] < -EPS`` (the tightening
``r.start -> x.end <= 0`` is then rejected). For each agent ``g`` that an activity of ``R`` may
go to, its live prefix is its sequence up to and including the first element that no such
activity can follow (all of it if there is none); ``E`` is the set of the events of ``R``, the
starts of the live prefixes' elements and the ends of those that can be followed. The key is
k, the length of each live prefix (and whether it stopped at such an element), and ``d`` on
``E x E`` with the prefixes' events listed by their place (agent, position, start or end),
not by activity: below the node the search reads nothing else, and nothing that names which
activity holds a place:

1. an agent's sequence is ordered in ``d`` (``d[y.end, x.end] <= -lo(y) <= 0`` for ``x``
   before ``y``), so when ``r`` cannot follow ``x`` it cannot follow any later element either
   (``d[y.end, r.start] <= d[x.end, r.start] < -EPS``): every position past the live prefix
   is rejected at its first tightening, and a live position reads the end of a followable
   element (as predecessor) and the start of a prefix element (as successor), both in ``E``;
2. whether a constraint ``u -> v <= w`` with ``u, v`` in ``E`` is implied
   (``w >= d[u, v] - EPS``) or inconsistent (``w + d[v, u] < -EPS``) reads ``d`` on ``E``, and
   after adding it the distances within ``E`` are ``min(d[a, b], d[a, u] + w + d[v, b])``,
   again within ``E``;
3. ``d`` only decreases below a node and ``R`` only shrinks, so an element that cannot be
   followed stays so; a child's live prefix therefore lies in ``prefix[:pos] + [r] +
   prefix[pos:]``, its followable elements were followable (or are ``r``), and its key is a
   function of the parent's key and the decision;
4. which constraints a decision adds to ``d`` (those not implied) is decided on ``E`` by 2., and
   which events they join is fixed by the path: ``r``'s own, and the neighbours at ``pos``.

Floating error in the sums is assumed far below EPS, as everywhere in chaski_core.compile.

By induction from the terminal (k = len(order)), two nodes with one key have the same
decisions below them, each adding the same constraints (up to which activity holds each
place) and the same feasibility. This is what lets the diagram merge the orders of
interchangeable activities (the balls of one arm with the same durations): a node is a
residual problem, not a history. An arc carries one decision (agent, position) and four bits:
which of its constraints (duration max and min, after the predecessor, before the successor)
the network did not imply yet; :meth:`Diagram.edges` turns a path's bits into edges, and S plus
them has the APSP of that component STN (each dropped constraint was implied by S and the arcs
before it). The network ICA-MAP derives for a component (the Dynamic Back-Propagation
records) depends on the whole of ``d``, which no two search nodes share (bench/diagram_keys.py
counts it), so :meth:`Diagram.dispatchable` replays ICA-MAP's tightenings along one path on
demand instead of storing them.

Keys are compared by a 32-byte BLAKE2b digest of their bytes (a collision has probability
below 2**-190 at a billion nodes).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .compile import (
    CompileStats,
    EdgeList,
    TooManyComponents,
    _example_cycle,
    _hash,
    _Network,
    _no_component_reason,
    _search_order,
    plan_hash,
    read_document,
    relax,
    relaxed_edges,
)
from .errors import CompiledPlanError, InfeasiblePlanError
from .labels import EDGE_BYTES, INDEX_BYTES
from .plan import Activity, Plan, plan_to_dict
from .stn import (
    EPS,
    Edge,
    Matrix,
    add_edge_apsp,
    distance_matrix,
    floyd_warshall,
    simultaneous_groups,
)

__all__ = [
    "DIAGRAM_FORMAT",
    "Arc",
    "Candidate",
    "Diagram",
    "DiagramStats",
    "decision_diagram",
    "decode_decisions",
    "live_prefix",
    "load_diagram",
    "residual_key",
]

#: the version of the diagram file (``Diagram.save``, ``load_diagram``): a reader refuses any other
DIAGRAM_FORMAT = "chaski-diagram/1"

#: (agent of each activity, each agent's order) as in chaski_core.compile's SyncRecord
Candidate = tuple[dict[str, str], dict[str, tuple[str, ...]]]


#: the constraints a decision may add, as bits of Arc.flags: the duration's max and min, and
#: the start after the predecessor's end and the end before the successor's start
DURATION_MAX, DURATION_MIN, AFTER, BEFORE = 1, 2, 4, 8


@dataclass(frozen=True, slots=True)
class Arc:
    """One decision: ``order[k]`` done by ``agent``, at ``pos`` in its sequence.

    ``flags`` says which of its constraints the network did not imply yet (the bits above); the
    events they join follow from the path (:meth:`Diagram.edges`), so one arc serves every
    sequence that reaches its node.
    """

    agent: str
    pos: int
    flags: int
    child: int


@dataclass
class DiagramStats:
    """What the memoized search did."""

    nodes: int = 0  # diagram nodes, the terminal included
    arcs: int = 0
    records: int = 0  # constraints the arcs add (flags set)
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
    def constraints(self) -> int:
        """Constraints stored: S plus those the arcs add."""
        return len(self.s) + self.stats.records

    @property
    def bytes(self) -> int:
        """Bytes stored, by chaski_core.labels' measure (16 per edge, 4 per index): S as edges; per
        arc its agent, position, flags and child; per node the offset of its arcs and its path
        count (two indices). The edges an arc adds follow from the path and the plan's durations."""
        return EDGE_BYTES * len(self.s) + INDEX_BYTES * (4 * self.stats.arcs + 3 * self.stats.nodes)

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
        return decode_decisions(self.plan, self.order, [(arc.agent, arc.pos) for arc in arcs])

    def candidate(self, index: int) -> Candidate:
        return self.decode(self.path(index))

    def edges(self, arcs: Sequence[Arc]) -> list[tuple[Edge, ...]]:
        """The constraints each arc of a path adds, as distance-graph edges."""
        ix = self.plan.index
        seqs: dict[str, list[Activity]] = {g: [] for g in self.plan.agents}
        out: list[tuple[Edge, ...]] = []
        for act, arc in zip(self.order, arcs, strict=True):
            lo, hi = act.options[arc.agent]
            seq = seqs[arc.agent]
            steps = [(DURATION_MAX, (ix[act.start], ix[act.end], hi)), (DURATION_MIN, (ix[act.end], ix[act.start], -lo))]
            steps += _order_edges(ix, act, seq, arc.pos)
            out.append(tuple(e for bit, e in steps if arc.flags & bit))
            seq.insert(arc.pos, act)
        return out

    def network(self, arcs: Sequence[Arc]) -> Matrix:
        """S plus the constraints along a path, the tightest per pair (its APSP is the component's)."""
        n = len(self.plan.events)
        w = np.full((n, n), np.inf)
        self.s.apply(w)
        for edges in self.edges(arcs):
            for u, v, x in edges:
                w[u, v] = min(w[u, v], x)
        return w

    def apsp(self, arcs: Sequence[Arc]) -> Matrix:
        w = self.network(arcs)
        np.fill_diagonal(w, 0.0)
        return floyd_warshall(w)

    def simultaneous(self, arcs: Sequence[Arc]) -> tuple[tuple[int, ...], ...]:
        """The groups of events the component forces to one instant (as SyncRecord.simultaneous)."""
        return simultaneous_groups(self.apsp(arcs))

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

    def to_json(self) -> dict[str, Any]:
        """The file's document: the plan, S, the search order, and per node (post-order, the
        terminal first) its arcs as [agent index, position, flags, child], with a content hash."""
        agents = list(self.plan.agents)
        body: dict[str, Any] = {
            "format": DIAGRAM_FORMAT,
            "plan": plan_to_dict(self.plan),
            "plan_hash": plan_hash(self.plan),
            "events": list(self.plan.events),
            "S": self.s.to_json(),
            "order": [a.id for a in self.order],
            "root": self.root,
            "nodes": [[[agents.index(a.agent), a.pos, a.flags, a.child] for a in node] for node in self.arcs],
            "components": self.counts[self.root],
        }
        body["content_hash"] = _hash(body)
        return body

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_json(), separators=(",", ":")), encoding="utf-8")


def load_diagram(path: str | Path) -> Diagram:
    """Read a diagram file, checking its format, its content hash, that its search order is the one
    this chaski takes for its plan, and its structure: every arc an option of its activity at a
    position its agent has, every node's arcs leading one layer down, the terminal at the bottom.
    The path counts are computed again and must give the component count written."""
    advice = {
        "chaski-diagram/": "write it again with chaski compile --diagram -o",
        "chaski-compiled/": "a trie, not a diagram: drop --candidates, or write the diagram with chaski compile --diagram -o",
    }
    data, plan = read_document(path, DIAGRAM_FORMAT, "decision diagram", advice)
    try:
        s = EdgeList.from_json(data["S"], len(plan.events))
        order = _search_order(plan, relax(plan)[0])
        if data["order"] != [a.id for a in order]:
            raise CompiledPlanError(f"{path}: the search order is not the one this chaski takes for the plan")
        agents = list(plan.agents)
        arcs = [
            tuple(Arc(agents[int(g)], int(pos), int(flags), int(child)) for g, pos, flags, child in node)
            for node in data["nodes"]
        ]
        root, written = int(data["root"]), int(data["components"])
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise CompiledPlanError(f"{path}: malformed decision diagram ({exc!r})") from None
    counts = _checked_layers(path, order, arcs, root)
    if counts[root] != written:
        raise CompiledPlanError(f"{path}: the paths count {counts[root]} components, the file says {written}")
    stats = DiagramStats(
        nodes=len(arcs),
        arcs=sum(len(a) for a in arcs),
        records=sum(x.flags.bit_count() for a in arcs for x in a),
    )
    return Diagram(plan, s, tuple(order), arcs, counts, root, stats)


def _checked_layers(path: str | Path, order: Sequence[Activity], arcs: Sequence[tuple[Arc, ...]], root: int) -> list[int]:
    """The path counts of a diagram read from ``path``, after checking its layers (``load_diagram``)."""
    bad = CompiledPlanError
    if not arcs or arcs[0] or not 0 < root < len(arcs) or root != len(arcs) - 1:
        raise bad(f"{path}: node 0 must be the terminal (no arcs) and the root the last node")
    depth = {root: 0}
    counts = [0] * len(arcs)
    counts[0] = 1
    # post-order: each arc's child comes before its node, so counts are summed upward in index order
    for node in range(1, len(arcs)):
        if not arcs[node]:
            raise bad(f"{path}: node {node} has no arcs but is not the terminal")
        total = 0
        for arc in arcs[node]:
            if not 0 <= arc.child < node:
                raise bad(f"{path}: node {node}'s arc leads to node {arc.child}, not to one before it")
            if not 0 <= arc.flags < 16:
                raise bad(f"{path}: node {node}'s arc has flags {arc.flags}, not 4 bits")
            total += counts[arc.child]
        counts[node] = total
    for node in range(len(arcs) - 1, 0, -1):  # depths downward from the root
        if node not in depth:
            raise bad(f"{path}: node {node} cannot be reached from the root")
        k = depth[node]
        if k >= len(order):
            raise bad(f"{path}: node {node} lies below the last activity")
        act = order[k]
        for arc in arcs[node]:
            if arc.agent not in act.options:
                raise bad(f"{path}: {act.id} by {arc.agent} is no option of the plan")
            if not 0 <= arc.pos <= k:
                raise bad(f"{path}: {act.id} at position {arc.pos} of {arc.agent}, after only {k} decisions")
            want = k + 1 if arc.child else len(order)
            if depth.setdefault(arc.child, want) != want or (arc.child == 0) != (k + 1 == len(order)):
                raise bad(f"{path}: node {arc.child} is reached at two depths, or the terminal before the last activity")
    return counts


def decode_decisions(plan: Plan, order: Sequence[Activity], decisions: Sequence[tuple[str, int]]) -> Candidate:
    """The (agents, orders) that a search in ``order`` decides, one (agent, position in its
    sequence) per activity."""
    agents: dict[str, str] = {}
    seqs: dict[str, list[str]] = {g: [] for g in plan.agents}
    for act, (agent, pos) in zip(order, decisions, strict=True):
        agents[act.id] = agent
        seqs[agent].insert(pos, act.id)
    return {a.id: agents[a.id] for a in plan.activities}, {g: tuple(s) for g, s in seqs.items()}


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

    def key(self, d: Matrix, seqs: Mapping[str, Sequence[Activity]], k: int, extra: Sequence[int] = ()) -> tuple[bytes, Prefixes]:
        """The digest and the live prefixes; ``extra`` events join the key (a query below the
        node reads them: chaski_core.hull), which keeps it exact (docstring, step 2: the updates
        within any superset of the events read stay within it)."""
        live = self.live(d, seqs, k)
        # the events the remaining decisions read, by their place in the prefixes (not by which
        # activity is there: nothing below reads that), then the remaining activities' own
        at: list[int] = []
        shape: list[tuple[int, bool]] = []
        for prefix, cut in live:
            shape.append((len(prefix), cut))
            for i in prefix:
                at.append(self.start[i])
                at.append(self.end[i])
            if cut:
                at.pop()  # the end of an element nobody can follow is never read
        at.extend(self.rem_events[k])
        at.extend(extra)
        ev = np.array(at, dtype=np.intp)
        h = hashlib.blake2b(repr((k, shape)).encode(), digest_size=32)
        h.update(d[ev[:, None], ev].tobytes())
        return h.digest(), live


def _order_edges(ix: Mapping[str, int], act: Activity, seq: Sequence[Activity], pos: int) -> list[tuple[int, Edge]]:
    """The agent does seq[pos - 1], then act, then seq[pos]: start-after-end edges of weight 0."""
    out = [(AFTER, (ix[act.start], ix[seq[pos - 1].end], 0.0))] if pos else []
    if pos < len(seq):
        out.append((BEFORE, (ix[seq[pos].start], ix[act.end], 0.0)))
    return out


def _last_edges(d: Matrix, steps: Sequence[tuple[int, Edge]]) -> int | None:
    """The flags of the constraints that adding ``steps`` (at most two) to ``d`` records, or None
    if inconsistent.

    What ``add`` in :func:`decision_diagram` decides on a copy of ``d``, without the copy or the
    O(n^2) update: the second edge reads two updated entries only, computed here with the same
    floating operations as add_edge_apsp.
    """
    flags = 0
    first: Edge | None = None
    for bit, (u, v, w) in steps:
        uv, vu = d[u, v], d[v, u]
        if first is not None:
            a, b, x = first
            uv = min(uv, d[u, a] + x + d[b, v])
            vu = min(vu, d[v, a] + x + d[b, u])
        if w >= uv - EPS:
            continue  # implied
        if w + vu < -EPS:
            return None
        flags |= bit
        first = (u, v, w)
    return flags


def decision_diagram(plan: Plan, max_nodes: int | None = None) -> Diagram:
    """Run ICA-MAP's search memoized on :func:`residual_key`; raise InfeasiblePlanError if no
    component is feasible. With ``max_nodes``, stop (TooManyComponents) past that many expansions."""
    t0 = time.perf_counter()
    stats = DiagramStats()
    d0, _, s = relax(plan)
    ix = plan.index
    order = _search_order(plan, d0)
    arcs: list[tuple[Arc, ...]] = []
    counts: list[int] = []
    memo: dict[bytes, int] = {}  # key -> node, or -1 for a subproblem with no feasible completion
    seqs: dict[str, list[Activity]] = {g: [] for g in plan.agents}

    def add(d: Matrix, u: int, v: int, w: float) -> int:
        """1 if ``u -> v <= w`` tightened ``d``, 0 if implied (S and the arcs above say it), -1 if inconsistent."""
        if w >= d[u, v] - EPS:
            return 0
        return 1 if add_edge_apsp(d, u, v, w) else -1

    def expand(k: int, d: Matrix, live: Prefixes) -> int:
        stats.expanded += 1
        if max_nodes is not None and stats.expanded > max_nodes:
            raise TooManyComponents(f"{plan.name}: the diagram search expanded more than {max_nodes} nodes")
        if k == len(order):
            return 0
        act = order[k]
        final = k + 1 == len(order)
        out: list[Arc] = []
        total = 0
        for agent, (lo, hi) in act.options.items():
            s_, e_ = ix[act.start], ix[act.end]
            # the parent's matrix is only read below, so an implied duration needs no copy
            child = d if hi >= d[s_, e_] - EPS and -lo >= d[e_, s_] - EPS else d.copy()
            got_max = add(child, s_, e_, hi)
            got_min = add(child, e_, s_, -lo) if got_max >= 0 else -1
            if got_min < 0:
                continue
            own = (DURATION_MAX if got_max else 0) | (DURATION_MIN if got_min else 0)
            seq = seqs[agent]
            prefix = live[plan.agents.index(agent)][0]
            for pos in range(len(prefix) + 1):
                steps = _order_edges(ix, act, seq, pos)
                if final:  # the child is the terminal: only consistency and records are wanted
                    last = _last_edges(child, steps)
                    if last is not None:
                        out.append(Arc(agent, pos, own | last, 0))
                        total += 1
                    continue
                grand = child.copy()
                flags = own
                for bit, (u, v, w) in steps:
                    got = add(grand, u, v, w)
                    if got < 0:
                        break
                    flags |= bit if got else 0
                else:
                    got = 0
                if got < 0:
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
                    out.append(Arc(agent, pos, flags, node))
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
    stats.records = sum(x.flags.bit_count() for a in arcs for x in a)
    stats.seconds = time.perf_counter() - t0
    return Diagram(plan, s, tuple(order), arcs, counts, root, stats)
