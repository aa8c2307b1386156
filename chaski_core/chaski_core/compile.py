"""ICA-MAP: compile a multi-agent plan into the relaxed dispatchable network S plus L(T, C).

Shah, Conrad & Williams (ICAPS 2009), Figures 3-5. The disjunctive durations are relaxed to
their hulls and the relaxation compiled to minimal dispatchable form S. A depth-first search
then assigns one option per activity and, for each temporally consistent full assignment T_i,
one total order per agent (the synchronization y). Every tightening is back-propagated through
the dispatchable network with the Dynamic Back-Propagation rules (Shah et al. 2007):

* Rule I: a newly tightened non-negative edge A->B and a negative edge B->C derive A->C = AB + BC;
* Rule II: a newly tightened negative edge B->A and a non-negative edge C->B derive C->A = CB + BA;

recursively, keeping every derivation that is tighter than what the network already implies.
What T_i derives is L(T_i); what y adds on top is L(T_i, C_y); constraints shared by every
synchronization of T_i are refactored into L(T_i) (Figure 5, lines 8-16).

Inconsistency is decided exactly: alongside the network the search keeps the all-pairs
shortest-path matrix of S plus the tightenings so far, updated in O(n^2) per added constraint,
so a partial assignment or partial order is pruned the moment it has no solution.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .errors import ChaskiError, CompiledPlanError, InfeasiblePlanError, NegativeCycle
from .plan import Activity, Plan, parse_plan, plan_to_dict
from .stn import (
    EPS,
    Edge,
    LabeledEdge,
    Matrix,
    add_edge_apsp,
    distance_matrix,
    edges_of,
    find_negative_cycle,
    floyd_warshall,
    is_consistent,
    minimal_dispatchable,
    simultaneous_groups,
)

__all__ = [
    "COMPILED_FORMAT",
    "AssignmentRecord",
    "CompileStats",
    "CompiledPlan",
    "EdgeList",
    "Progress",
    "RecordNode",
    "SyncRecord",
    "TooManyComponents",
    "component_edges",
    "ica_map",
    "load_compiled",
    "read_document",
    "relax",
    "relaxed_edges",
]

COMPILED_FORMAT = "chaski-compiled/2"
Progress = Callable[[float], None]


class EdgeList:
    """An immutable set of distance-graph edges as parallel numpy arrays."""

    __slots__ = ("u", "v", "w")

    def __init__(self, edges: Sequence[Edge] | Mapping[tuple[int, int], float] = ()) -> None:
        if isinstance(edges, Mapping):  # one weight per pair already
            items = sorted((k[0], k[1], x) for k, x in edges.items())
        else:
            items = sorted((u, v, x) for u, v, x in edges)
            # a set of constraints: one edge per ordered pair, the tightest
            items = [e for i, e in enumerate(items) if i == 0 or e[:2] != items[i - 1][:2]]
        table = np.array(items, dtype=np.float64).reshape(len(items), 3)
        self.u = table[:, 0].astype(np.int32)
        self.v = table[:, 1].astype(np.int32)
        self.w = table[:, 2].copy()

    @classmethod
    def of_arrays(cls, u: npt.NDArray[np.int32], v: npt.NDArray[np.int32], w: npt.NDArray[np.float64]) -> EdgeList:
        """Edges already one per pair and sorted by (u, v), as arrays (views are fine: never written)."""
        out = cls.__new__(cls)
        out.u, out.v, out.w = u, v, w
        return out

    def __len__(self) -> int:
        return int(self.u.shape[0])

    def __iter__(self) -> Iterator[Edge]:
        yield from zip(self.u.tolist(), self.v.tolist(), self.w.tolist(), strict=True)

    def apply(self, matrix: Matrix) -> None:
        """Intersect these edges into ``matrix`` in place (keep the tighter weight per pair)."""
        np.minimum.at(matrix, (self.u, self.v), self.w)

    def to_json(self) -> list[list[float]]:
        return [[u, v, w] for u, v, w in self]

    @classmethod
    def from_json(cls, data: Any, n: int) -> EdgeList:
        if not isinstance(data, list):
            raise CompiledPlanError("an edge list must be a list of [from, to, weight]")
        edges: list[Edge] = []
        for item in data:
            if (
                not isinstance(item, list)
                or len(item) != 3
                or not all(isinstance(x, int) and 0 <= x < n for x in item[:2])
                or not isinstance(item[2], (int, float))
                or not math.isfinite(item[2])
            ):
                raise CompiledPlanError(f"bad edge {item!r}: need [from, to, weight] with event indices below {n}")
            edges.append((int(item[0]), int(item[1]), float(item[2])))
        return cls(edges)


@dataclass(frozen=True)
class RecordNode:
    """One node of the record trie: the constraints its branch of the search added.

    The search tree's nodes (an option chosen for one more activity, one more activity placed
    in an agent's order) each own what their tightening derived; a component's network is S
    tightened by the records on the path from the root to its leaf. Records shared by every
    branch below a node are kept once, at the node.
    """

    parent: int  # -1 for the root; always smaller than the node's own index (preorder)
    edges: EdgeList


@dataclass(frozen=True)
class SyncRecord:
    """One feasible synchronization y of an assignment: per-agent orders and its trie leaf."""

    orders: Mapping[str, tuple[str, ...]]
    node: int
    #: groups of events this component forces to one instant (event indices), e.g. a hand-over
    simultaneous: tuple[tuple[int, ...], ...] = ()


@dataclass(frozen=True)
class AssignmentRecord:
    """A feasible full task assignment T_i: its agents and its synchronizations."""

    agents: Mapping[str, str]
    syncs: tuple[SyncRecord, ...]


@dataclass
class CompileStats:
    """What the search did, for the command line and the benchmarks."""

    assignments_total: int = 0
    assignments_feasible: int = 0
    components_feasible: int = 0
    search_nodes: int = 0
    tightenings: int = 0
    derivations: int = 0
    seconds: float = 0.0


@dataclass
class CompiledPlan:
    """The output of ICA-MAP: S plus L(T, C) as a trie of records, with the plan they came from."""

    plan: Plan
    s: EdgeList
    nodes: tuple[RecordNode, ...]
    assignments: tuple[AssignmentRecord, ...]
    stats: CompileStats = field(default_factory=CompileStats)

    @property
    def n(self) -> int:
        return len(self.plan.events)

    @property
    def components_feasible(self) -> int:
        return sum(len(a.syncs) for a in self.assignments)

    @property
    def constraints_compact(self) -> int:
        """|S| plus every record of the trie, counted in directed edges."""
        return len(self.s) + sum(len(node.edges) for node in self.nodes)

    @property
    def constraints_flat(self) -> int:
        """|S| + sum |L(T_i)| + sum |L(T_i, C_y)| with nothing shared across assignments (the
        paper's letter: constraints common to an assignment's synchronizations kept once in L(T_i))."""
        total = len(self.s)
        for i, a in enumerate(self.assignments):
            top = self.assignment_node(i)
            total += len(self._path(top, -1)) + sum(len(self._path(y.node, top)) for y in a.syncs)
        return total

    def assignment_node(self, i: int) -> int:
        """The deepest trie node shared by every synchronization of assignment ``i``."""
        paths = [self._ancestry(y.node) for y in self.assignments[i].syncs]
        common = set(paths[0]).intersection(*paths[1:])
        return max(common)  # preorder: the deepest common ancestor has the largest index

    def _ancestry(self, node: int) -> list[int]:
        out = []
        while node >= 0:
            out.append(node)
            node = self.nodes[node].parent
        return out

    def _path(self, node: int, stop: int) -> dict[tuple[int, int], float]:
        """The records from ``node`` up to (not including) ``stop``, the tightest per pair."""
        edges: dict[tuple[int, int], float] = {}
        while node != stop and node >= 0:
            for u, v, w in self.nodes[node].edges:
                if w < edges.get((u, v), math.inf):
                    edges[(u, v)] = w
            node = self.nodes[node].parent
        return edges

    def assignment_edges(self, i: int) -> EdgeList:
        """L(T_i): what assignment ``i`` adds to S (with what all its synchronizations share)."""
        return EdgeList(self._path(self.assignment_node(i), -1))

    def sync_edges(self, i: int, j: int) -> EdgeList:
        """L(T_i, C_y): what synchronization ``j`` of assignment ``i`` adds on top of L(T_i)."""
        return EdgeList(self._path(self.assignments[i].syncs[j].node, self.assignment_node(i)))

    def s_matrix(self) -> Matrix:
        w = np.full((self.n, self.n), np.inf)
        self.s.apply(w)
        return w

    def component_network(self, i: int, j: int) -> Matrix:
        """The network S tightened by the records on the path to component (i, j): what a dispatcher propagates over."""
        w = self.s_matrix()
        EdgeList(self._path(self.assignments[i].syncs[j].node, -1)).apply(w)
        return w

    def to_json(self) -> dict[str, Any]:
        body: dict[str, Any] = {
            "format": COMPILED_FORMAT,
            "plan": plan_to_dict(self.plan),
            "plan_hash": plan_hash(self.plan),
            "events": list(self.plan.events),
            "S": self.s.to_json(),
            "nodes": [{"parent": node.parent, "L": node.edges.to_json()} for node in self.nodes],
            "assignments": [
                {
                    "agents": dict(a.agents),
                    "syncs": [
                        {
                            "orders": {k: list(v) for k, v in y.orders.items()},
                            "node": y.node,
                            "simultaneous": [list(g) for g in y.simultaneous],
                        }
                        for y in a.syncs
                    ],
                }
                for a in self.assignments
            ],
        }
        body["content_hash"] = _hash(body)
        return body

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_json(), separators=(",", ":")), encoding="utf-8")

    @property
    def content_hash(self) -> str:
        return str(self.to_json()["content_hash"])


def _hash(obj: Any) -> str:
    canon = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return "sha256:" + hashlib.sha256(canon.encode("utf-8")).hexdigest()


def plan_hash(plan: Plan) -> str:
    """Content hash of the normalized plan: two agents agree on a plan iff the hashes match."""
    return _hash(plan_to_dict(plan))


def read_document(path: str | Path, fmt: str, what: str, advice: Mapping[str, str]) -> tuple[dict[str, Any], Plan]:
    """A chaski JSON file of format ``fmt`` (a ``what``, for messages): its body, its content hash
    checked, and the plan it carries, whose events it must list. A file of another format whose
    name starts with a key of ``advice`` is refused with that advice."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CompiledPlanError(f"{path}: cannot read a {what}: {exc}") from None
    found = data.get("format") if isinstance(data, dict) else None
    if found != fmt:
        for prefix, say in advice.items():
            if isinstance(found, str) and found.startswith(prefix):
                raise CompiledPlanError(f"{path}: written in format {found}, not {fmt}: {say}")
        raise CompiledPlanError(f"{path}: not a {fmt} document")
    claimed = data.pop("content_hash", None)
    if claimed != _hash(data):
        raise CompiledPlanError(f"{path}: content hash mismatch (file corrupted or edited)")
    try:
        plan = parse_plan(data["plan"], f"{path}#plan")
    except (KeyError, TypeError) as exc:
        raise CompiledPlanError(f"{path}: malformed {what} ({exc!r})") from None
    if data.get("events") != list(plan.events):
        raise CompiledPlanError(f"{path}: event list does not match the plan")
    return data, plan


def load_compiled(path: str | Path) -> CompiledPlan:
    """Read a compiled plan, checking its format, its content hash and its structure."""
    advice = {
        "chaski-compiled/": "compile the plan again (chaski compile -o)",
        "chaski-diagram/": "a decision diagram: dispatch on it with --candidates N",
    }
    data, plan = read_document(path, COMPILED_FORMAT, "compiled plan", advice)
    try:
        n = len(plan.events)
        nodes = tuple(RecordNode(int(x["parent"]), EdgeList.from_json(x["L"], n)) for x in data["nodes"])
        assignments = tuple(
            AssignmentRecord(
                dict(a["agents"]),
                tuple(
                    SyncRecord(
                        {k: tuple(v) for k, v in y["orders"].items()},
                        int(y["node"]),
                        _groups_from_json(y.get("simultaneous", []), n),
                    )
                    for y in a["syncs"]
                ),
            )
            for a in data["assignments"]
        )
        s = EdgeList.from_json(data["S"], n)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise CompiledPlanError(f"{path}: malformed compiled plan ({exc!r})") from None
    _check_trie(path, nodes, assignments)
    return CompiledPlan(plan, s, nodes, assignments)


def _check_trie(path: str | Path, nodes: Sequence[RecordNode], assignments: Sequence[AssignmentRecord]) -> None:
    """The trie must be in preorder with one leaf per synchronization."""
    if not nodes or nodes[0].parent != -1 or any(not 0 <= x.parent < j for j, x in enumerate(nodes) if j):
        raise CompiledPlanError(f"{path}: the record nodes are not a tree in preorder (node 0 the root)")
    has_child = {x.parent for x in nodes}
    leaves = [j for j in range(len(nodes)) if j not in has_child]
    if sorted(y.node for a in assignments for y in a.syncs) != leaves:
        raise CompiledPlanError(f"{path}: the synchronizations must be the trie's leaves, one each")


def _groups_from_json(data: Any, n: int) -> tuple[tuple[int, ...], ...]:
    if not isinstance(data, list) or not all(
        isinstance(g, list) and len(g) > 1 and all(isinstance(x, int) and 0 <= x < n for x in g) for g in data
    ):
        raise CompiledPlanError("bad simultaneous groups: need lists of two or more event indices")
    return tuple(tuple(g) for g in data)


# --------------------------------------------------------------------------- the relaxation


def relaxed_edges(plan: Plan) -> list[LabeledEdge]:
    """The STN relaxation of the plan: constraints, epoch bounds, and each duration's hull."""
    ix = plan.index
    edges = _plan_edges(plan)
    for act in plan.activities:
        lo, hi = act.hull
        why = f"{act.id} duration in [{lo:g}, {hi:g}] (hull of its options)"
        edges.append(LabeledEdge(ix[act.start], ix[act.end], hi, why))
        edges.append(LabeledEdge(ix[act.end], ix[act.start], -lo, why))
    return edges


def _plan_edges(plan: Plan) -> list[LabeledEdge]:
    ix = plan.index
    edges: list[LabeledEdge] = []
    for c in plan.constraints:
        if c.hi < math.inf:
            edges.append(LabeledEdge(ix[c.source], ix[c.target], c.hi, c.describe()))
        if c.lo > -math.inf:
            edges.append(LabeledEdge(ix[c.target], ix[c.source], -c.lo, c.describe()))
    e0 = ix[plan.epoch]
    for ev in plan.events:
        if ev != plan.epoch:
            edges.append(LabeledEdge(ix[ev], e0, 0.0, f"{ev} is at or after the epoch {plan.epoch}"))
    return edges


def component_edges(plan: Plan, agents: Mapping[str, str], orders: Mapping[str, Sequence[str]]) -> list[LabeledEdge]:
    """The component STN of an assignment and a synchronization, with every edge labelled."""
    ix = plan.index
    edges = _plan_edges(plan)
    for act in plan.activities:
        agent = agents[act.id]
        lo, hi = act.options[agent]
        why = f"{act.id} by {agent}: duration in [{lo:g}, {hi:g}]"
        edges.append(LabeledEdge(ix[act.start], ix[act.end], hi, why))
        edges.append(LabeledEdge(ix[act.end], ix[act.start], -lo, why))
    for agent, seq in orders.items():
        for x, y in itertools.pairwise(seq):
            ax, ay = plan.activity(x), plan.activity(y)
            edges.append(LabeledEdge(ix[ay.start], ix[ax.end], 0.0, f"{agent} does {x} before {y}"))
    return edges


# --------------------------------------------------------------------------- the search


class _Network:
    """Search state: ``d`` the APSP matrix, ``w`` the dispatchable network (S plus records).

    ``w`` is a list of rows of floats: the DBP rules look at one row or column at a time, at
    n of a few dozen, where plain Python beats a numpy call per step.
    """

    __slots__ = ("d", "stats", "w")

    def __init__(self, d: Matrix, w: list[list[float]], stats: CompileStats) -> None:
        self.d = d
        self.w = w
        self.stats = stats

    def copy(self) -> _Network:
        return _Network(self.d.copy(), [row[:] for row in self.w], self.stats)

    def tighten(self, u: int, v: int, weight: float, record: list[Edge]) -> bool:
        """Add ``u -> v <= weight``; back-propagate with the DBP rules, appending to ``record``.

        Returns False if the network becomes inconsistent (it is then to be discarded).
        """
        d, w = self.d, self.w
        if weight >= d[u, v] - EPS:
            return True  # already implied: nothing to record
        if weight + d[v, u] < -EPS:
            return False
        self.stats.tightenings += 1
        # A derivation is kept only if tighter than what the network implied before this
        # constraint (or than an earlier derivation of it): that keeps L small and is enough
        # for every new shortest path to have a dispatchable (vee) form.
        bound = d.tolist()
        bound[u][v] = weight
        w[u][v] = min(w[u][v], weight)
        record.append((u, v, weight))
        queue = [(u, v, weight)]
        n = len(w)
        while queue:
            a, b, x = queue.pop()
            targets: list[Edge] = []
            if x >= 0:  # Rule I: A->B (>= 0) with non-positive B->C gives A->C
                # Zero edges are precedences (the later event waits for the earlier one), so
                # they play the negative role too.
                row_b, row_a = w[b], bound[a]
                for c in range(n):
                    bc = row_b[c]
                    if bc <= 0 and bc + x < row_a[c] - EPS:
                        targets.append((a, c, bc + x))
            if x <= 0:  # Rule II: B->A (<= 0) with non-negative C->B gives C->A
                for c in range(n):
                    ca = w[c][a]
                    if ca >= 0 and ca + x < bound[c][b] - EPS:
                        targets.append((c, b, ca + x))
            for p, q, y in targets:
                if p == q:
                    if y < -EPS:  # a negative loop: cannot happen after the exact check above
                        raise ChaskiError(f"internal: DBP derived a negative loop at event {p}")
                    continue
                if y < bound[p][q] - EPS:
                    bound[p][q] = y
                    w[p][q] = min(w[p][q], y)
                    record.append((p, q, y))
                    queue.append((p, q, y))
                    self.stats.derivations += 1
        add_edge_apsp(d, u, v, weight)
        return True


def _dedupe(record: Sequence[Edge]) -> dict[tuple[int, int], float]:
    out: dict[tuple[int, int], float] = {}
    for u, v, w in record:
        if w < out.get((u, v), math.inf):
            out[(u, v)] = w
    return out


class TooManyComponents(ChaskiError):
    """The search outgrew what the caller allowed: more feasible component STNs than
    ``max_components``, or more search nodes than ``max_nodes``."""


class _Branch:
    """A node of the search tree while it is being built: what its tightening derived."""

    __slots__ = ("children", "edges", "leaf")

    def __init__(self, record: Sequence[Edge] = ()) -> None:
        self.edges = _dedupe(record)
        self.children: list[_Branch] = []
        self.leaf: tuple[dict[str, str], dict[str, tuple[str, ...]], tuple[tuple[int, ...], ...]] | None = None


def _hoist(node: _Branch) -> None:
    """Move every record that all of a node's children hold (same pair, same weight) up into it.

    Figure 5's refactoring (lines 8-16) applied at every node of the search tree, not only at
    the assignment: a constraint shared by a whole subtree is stored once.
    """
    for child in node.children:
        _hoist(child)
    if len(node.children) < 2:
        return
    first, *rest = node.children
    common = {k: w for k, w in first.edges.items() if all(c.edges.get(k) == w for c in rest)}
    for k, w in common.items():
        if w < node.edges.get(k, math.inf):
            node.edges[k] = w
        for c in node.children:
            del c.edges[k]


def _drop_superseded(node: _Branch) -> set[tuple[int, int]]:
    """Drop every record that each leaf below its node holds again, deeper (so no looser): a
    candidate's network keeps the tightest weight per pair on its path, so it changes nothing.
    Returns the pairs that every leaf below ``node``, ``node`` included, holds at or below it."""
    if not node.children:
        return set(node.edges)
    covered = [_drop_superseded(c) for c in node.children]
    below = set.intersection(*covered)
    for k in below & node.edges.keys():
        del node.edges[k]
    return below | set(node.edges)


def _compress(b: _Branch, top: bool = False) -> list[_Branch]:
    """What replaces ``b`` among its parent's children: a chain (one child) is merged into its
    child, an inner node with no records gives its children to its parent."""
    if b.leaf is not None:
        return [b]
    kids = [x for c in b.children for x in _compress(c)]
    if len(kids) == 1 and not top:
        child = kids[0]
        for k, w in b.edges.items():
            if w < child.edges.get(k, math.inf):
                child.edges[k] = w
        return [child]
    b.children = kids
    if not b.edges and not top:
        return kids
    return [b]


def _flatten(root: _Branch) -> tuple[list[RecordNode], list[AssignmentRecord]]:
    """Number the tree in preorder; every candidate is a leaf."""
    parents: list[int] = []
    leaves: list[tuple[dict[str, str], SyncRecord]] = []
    us: list[int] = []  # flat lists of small ints, not of tuples: the trie's edges can be millions
    vs: list[int] = []
    weights: list[float] = []
    ptr = [0]
    stack: list[tuple[_Branch, int]] = [(root, -1)]
    while stack:
        b, parent = stack.pop()
        me = len(parents)
        parents.append(parent)
        mine = sorted(b.edges)
        if mine:
            first, second = zip(*mine, strict=True)
            us.extend(first)
            vs.extend(second)
            weights.extend(b.edges[k] for k in mine)
        b.edges = {}  # the search tree is done with: free its dictionaries as they are copied
        ptr.append(len(us))
        if b.leaf is not None:
            agents, orders, groups = b.leaf
            leaves.append((agents, SyncRecord(orders, me, groups)))
        stack.extend((c, me) for c in reversed(b.children))
    # one array for every node's edges, each node's EdgeList a view of its range
    u, v, w = np.array(us, dtype=np.int32), np.array(vs, dtype=np.int32), np.array(weights, dtype=np.float64)
    nodes = [
        RecordNode(p, EdgeList.of_arrays(u[a:b], v[a:b], w[a:b])) for p, a, b in zip(parents, ptr[:-1], ptr[1:], strict=True)
    ]
    grouped: dict[int, tuple[dict[str, str], list[SyncRecord]]] = {}
    for agents, y in leaves:
        grouped.setdefault(id(agents), (agents, []))[1].append(y)
    return nodes, [AssignmentRecord(agents, tuple(ys)) for agents, ys in grouped.values()]


def relax(plan: Plan) -> tuple[Matrix, Matrix, EdgeList]:
    """The relaxation both searches start from: its APSP, S's weights (no diagonal) and S's edges;
    InfeasiblePlanError, with a cycle, if even the relaxation is inconsistent."""
    n = len(plan.events)
    relaxed = relaxed_edges(plan)
    d0 = floyd_warshall(distance_matrix(n, relaxed))
    if not is_consistent(d0):
        cycle = find_negative_cycle(n, relaxed, plan.events)
        raise InfeasiblePlanError("infeasible: even the relaxed plan (every duration at its hull) is inconsistent", cycle)
    s_w = minimal_dispatchable(d0)
    np.fill_diagonal(s_w, np.inf)
    return d0, s_w, EdgeList(edges_of(s_w))


def ica_map(
    plan: Plan, progress: Progress | None = None, max_components: int | None = None, max_nodes: int | None = None
) -> CompiledPlan:
    """Compile ``plan`` with ICA-MAP; raise InfeasiblePlanError if no component STN is feasible.

    ``progress`` is called with the share of the full task assignments (they add up to
    ``plan.assignment_count()``) that each finished or pruned subtree of the search covered.
    With ``max_components``, the search stops with TooManyComponents once it finds more; with
    ``max_nodes``, once it has visited more search nodes (an infeasible plan is proved so only by
    exhausting the search, which a caller sorting plans by size need not wait for).
    """
    t0 = time.perf_counter()
    stats = CompileStats(assignments_total=plan.assignment_count())
    d0, s_w, s = relax(plan)
    ix = plan.index
    acts = _search_order(plan, d0)
    choice: dict[str, str] = {}
    seqs: dict[str, list[Activity]] = {a: [] for a in plan.agents}
    agents_pool: dict[tuple[str, ...], dict[str, str]] = {}  # one dict per assignment: its syncs share it
    groups_pool: dict[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]] = {}

    def leaf(net: _Network, node: _Branch) -> None:
        key = tuple(choice[a.id] for a in plan.activities)
        agents = agents_pool.setdefault(key, {a.id: choice[a.id] for a in plan.activities})
        orders = {g: tuple(x.id for x in seqs[g]) for g in plan.agents}
        groups = simultaneous_groups(net.d)
        node.leaf = (agents, orders, groups_pool.setdefault(groups, groups))
        stats.components_feasible += 1
        if max_components is not None and stats.components_feasible > max_components:
            raise TooManyComponents(f"{plan.name}: more than {max_components} feasible component STNs")

    def place(k: int, net: _Network, node: _Branch, share: float) -> None:
        """Decide activity ``k``: an agent, then its place among that agent's activities so far."""
        stats.search_nodes += 1
        if max_nodes is not None and stats.search_nodes > max_nodes:
            raise TooManyComponents(f"{plan.name}: the search visited more than {max_nodes} nodes")
        if k == len(acts):
            leaf(net, node)
            if progress:
                progress(share)
            return
        act = acts[k]
        options = list(act.options.items())
        for agent, (lo, hi) in options:
            part = share / len(options)
            child = net.copy() if len(options) > 1 else net  # a lone option may take the network over
            record: list[Edge] = []
            if not (
                child.tighten(ix[act.start], ix[act.end], hi, record) and child.tighten(ix[act.end], ix[act.start], -lo, record)
            ):
                if progress:
                    progress(part)
                continue
            branch = _Branch(record)
            choice[act.id] = agent
            seq = seqs[agent]
            for pos in range(len(seq) + 1):
                grand = child.copy() if pos < len(seq) else child
                record = []
                # the agent does seq[pos - 1], then act, then seq[pos]: start-after-end edges of weight 0
                ok = pos == 0 or grand.tighten(ix[act.start], ix[seq[pos - 1].end], 0.0, record)
                ok = ok and (pos == len(seq) or grand.tighten(ix[seq[pos].start], ix[act.end], 0.0, record))
                if not ok:
                    if progress:
                        progress(part / (len(seq) + 1))
                    continue
                twig = _Branch(record)
                seq.insert(pos, act)
                place(k + 1, grand, twig, part / (len(seq)))
                del seq[pos]
                if twig.children or twig.leaf is not None:
                    branch.children.append(twig)
            del choice[act.id]
            if branch.children:
                node.children.append(branch)

    root = _Branch()
    place(0, _Network(d0.copy(), s_w.tolist(), stats), root, float(stats.assignments_total))
    stats.assignments_feasible = len(agents_pool)
    if not root.children:
        raise InfeasiblePlanError(_no_component_reason(plan, d0), _example_cycle(plan))
    _compress(root, top=True)
    _hoist(root)
    _drop_superseded(root)
    _compress(root, top=True)  # a node left with no records gives its children to its parent
    nodes, assignments = _flatten(root)
    stats.seconds = time.perf_counter() - t0
    return CompiledPlan(plan, s, tuple(nodes), tuple(assignments), stats)


def _search_order(plan: Plan, d: Matrix) -> list[Activity]:
    """Activities latest first (by their earliest start in the relaxation).

    The DBP rules propagate a tightening back to the events before it, so an activity late in
    the plan derives the most. Deciding it near the root of the search stores that once, high
    in the record trie, for every assignment below; the activities decided deepest, where the
    records are no longer shared, are the early ones with little before them.
    """
    e0 = plan.index[plan.epoch]
    return sorted(plan.activities, key=lambda a: (d[plan.index[a.start], e0], plan.activities.index(a)))


def _no_component_reason(plan: Plan, d0: Matrix) -> str:
    """Why nothing survived: how many assignments fail on durations alone, how many on orders."""
    ix = plan.index
    acts = plan.activities
    temporal = 0

    def count(k: int, d: Matrix) -> None:
        nonlocal temporal
        if k == len(acts):
            temporal += 1
            return
        act = acts[k]
        for lo, hi in act.options.values():
            child = d.copy()
            if add_edge_apsp(child, ix[act.start], ix[act.end], hi) and add_edge_apsp(child, ix[act.end], ix[act.start], -lo):
                count(k + 1, child)

    count(0, d0.copy())
    total = plan.assignment_count()
    return (
        f"infeasible: no task assignment has a feasible synchronization "
        f"({total} assignments; {total - temporal} temporally inconsistent, "
        f"{temporal} with no valid order of each agent's activities)"
    )


def _example_cycle(plan: Plan) -> NegativeCycle | None:
    """Where the plan leaves no choice of agent, the conflict of its one assignment, if temporal."""
    if plan.assignment_count() != 1:
        return None
    agents = {a.id: next(iter(a.options)) for a in plan.activities}
    edges = component_edges(plan, agents, {})
    return find_negative_cycle(len(plan.events), edges, plan.events)
