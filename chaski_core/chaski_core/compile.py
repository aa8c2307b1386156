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
    "SyncRecord",
    "component_edges",
    "ica_map",
    "load_compiled",
    "relaxed_edges",
]

COMPILED_FORMAT = "chaski-compiled/1"
Progress = Callable[[int], None]


class EdgeList:
    """An immutable set of distance-graph edges as parallel numpy arrays."""

    __slots__ = ("u", "v", "w")

    def __init__(self, edges: Sequence[Edge] | Mapping[tuple[int, int], float] = ()) -> None:
        items: list[Edge] = (
            [(k[0], k[1], x) for k, x in edges.items()] if isinstance(edges, Mapping) else [(u, v, x) for u, v, x in edges]
        )
        items.sort()
        self.u = np.array([e[0] for e in items], dtype=np.int32)
        self.v = np.array([e[1] for e in items], dtype=np.int32)
        self.w = np.array([e[2] for e in items], dtype=np.float64)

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
class SyncRecord:
    """One feasible synchronization y of an assignment: per-agent orders and L(T_i, C_y)."""

    orders: Mapping[str, tuple[str, ...]]
    edges: EdgeList
    #: groups of events this component forces to one instant (event indices), e.g. a hand-over
    simultaneous: tuple[tuple[int, ...], ...] = ()


@dataclass(frozen=True)
class AssignmentRecord:
    """A feasible full task assignment T_i: its agents, L(T_i) and its synchronizations."""

    agents: Mapping[str, str]
    edges: EdgeList
    syncs: tuple[SyncRecord, ...]


@dataclass
class CompileStats:
    """What the search did, for the command line and the benchmarks."""

    assignments_total: int = 0
    assignments_temporal: int = 0
    assignments_feasible: int = 0
    components_feasible: int = 0
    search_nodes: int = 0
    tightenings: int = 0
    derivations: int = 0
    seconds: float = 0.0


@dataclass
class CompiledPlan:
    """The output of ICA-MAP: S plus L(T, C), with the plan they came from."""

    plan: Plan
    s: EdgeList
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
        """|S| + sum |L(T_i)| + sum |L(T_i, C_y)|, counted in directed edges."""
        return len(self.s) + sum(len(a.edges) + sum(len(y.edges) for y in a.syncs) for a in self.assignments)

    def s_matrix(self) -> Matrix:
        w = np.full((self.n, self.n), np.inf)
        self.s.apply(w)
        return w

    def component_network(self, i: int, j: int) -> Matrix:
        """The network S tightened by L(T_i) and L(T_i, C_y): the edges a dispatcher propagates over."""
        w = self.s_matrix()
        self.assignments[i].edges.apply(w)
        self.assignments[i].syncs[j].edges.apply(w)
        return w

    def to_json(self) -> dict[str, Any]:
        body: dict[str, Any] = {
            "format": COMPILED_FORMAT,
            "plan": plan_to_dict(self.plan),
            "plan_hash": plan_hash(self.plan),
            "events": list(self.plan.events),
            "S": self.s.to_json(),
            "assignments": [
                {
                    "agents": dict(a.agents),
                    "L": a.edges.to_json(),
                    "syncs": [
                        {
                            "orders": {k: list(v) for k, v in y.orders.items()},
                            "L": y.edges.to_json(),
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


def load_compiled(path: str | Path) -> CompiledPlan:
    """Read a compiled plan, checking its format, its content hash and its structure."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CompiledPlanError(f"{path}: cannot read a compiled plan: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != COMPILED_FORMAT:
        raise CompiledPlanError(f"{path}: not a {COMPILED_FORMAT} document")
    claimed = data.pop("content_hash", None)
    if claimed != _hash(data):
        raise CompiledPlanError(f"{path}: content hash mismatch (file corrupted or edited)")
    try:
        plan = parse_plan(data["plan"], f"{path}#plan")
        n = len(plan.events)
        if data.get("events") != list(plan.events):
            raise CompiledPlanError(f"{path}: event list does not match the plan")
        assignments = tuple(
            AssignmentRecord(
                dict(a["agents"]),
                EdgeList.from_json(a["L"], n),
                tuple(
                    SyncRecord(
                        {k: tuple(v) for k, v in y["orders"].items()},
                        EdgeList.from_json(y["L"], n),
                        _groups_from_json(y.get("simultaneous", []), n),
                    )
                    for y in a["syncs"]
                ),
            )
            for a in data["assignments"]
        )
        s = EdgeList.from_json(data["S"], n)
    except (KeyError, TypeError, AttributeError) as exc:
        raise CompiledPlanError(f"{path}: malformed compiled plan ({exc!r})") from None
    return CompiledPlan(plan, s, assignments)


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
    """Search state: ``d`` the APSP matrix, ``w`` the dispatchable network (S plus records)."""

    __slots__ = ("d", "stats", "w")

    def __init__(self, d: Matrix, w: Matrix, stats: CompileStats) -> None:
        self.d = d
        self.w = w
        self.stats = stats

    def copy(self) -> _Network:
        return _Network(self.d.copy(), self.w.copy(), self.stats)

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
        bound = d.copy()
        bound[u, v] = weight
        w[u, v] = min(w[u, v], weight)
        record.append((u, v, weight))
        queue = [(u, v, weight)]
        while queue:
            a, b, x = queue.pop()
            targets: list[Edge] = []
            if x >= 0:  # Rule I: A->B (>= 0) with non-positive B->C gives A->C
                # Zero edges are precedences (the later event waits for the earlier one), so
                # they play the negative role too.
                ys = w[b] + x
                hit = (w[b] <= 0) & (ys < bound[a] - EPS)
                if hit.any():
                    cs = hit.nonzero()[0]
                    targets += [(a, c, y) for c, y in zip(cs.tolist(), ys[cs].tolist(), strict=True)]
            if x <= 0:  # Rule II: B->A (<= 0) with non-negative C->B gives C->A
                col = w[:, a]
                ys = col + x
                hit = (col >= 0) & (ys < bound[:, b] - EPS)
                if hit.any():
                    cs = hit.nonzero()[0]
                    targets += [(c, b, y) for c, y in zip(cs.tolist(), ys[cs].tolist(), strict=True)]
            for p, q, y in targets:
                if p == q:
                    if y < -EPS:  # a negative loop: cannot happen after the exact check above
                        raise ChaskiError(f"internal: DBP derived a negative loop at event {p}")
                    continue
                if y < bound[p, q] - EPS:
                    bound[p, q] = y
                    w[p, q] = min(w[p, q], y)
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
    """The plan has more feasible component STNs than the caller allowed (``max_components``)."""


def ica_map(plan: Plan, progress: Progress | None = None, max_components: int | None = None) -> CompiledPlan:
    """Compile ``plan`` with ICA-MAP; raise InfeasiblePlanError if no component STN is feasible.

    ``progress`` is called with the number of full task assignments each finished or pruned
    subtree of the search covered (they add up to ``plan.assignment_count()``). With
    ``max_components``, the search stops with TooManyComponents once it finds more.
    """
    t0 = time.perf_counter()
    stats = CompileStats(assignments_total=plan.assignment_count())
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
    acts = plan.activities
    remaining = [math.prod(len(a.options) for a in acts[k:]) for k in range(len(acts) + 1)]
    records: list[AssignmentRecord] = []
    choice: dict[str, str] = {}
    rec_t: list[Edge] = []

    def assign(k: int, net: _Network) -> None:
        stats.search_nodes += 1
        if k == len(acts):
            stats.assignments_temporal += 1
            syncs = _synchronize(plan, choice, net, stats)
            stats.components_feasible += len(syncs)
            if max_components is not None and stats.components_feasible > max_components:
                raise TooManyComponents(f"{plan.name}: more than {max_components} feasible component STNs")
            if syncs:
                records.append(_refactor(dict(choice), _dedupe(rec_t), syncs))
            if progress:
                progress(1)
            return
        act = acts[k]
        for agent, (lo, hi) in act.options.items():
            child = net.copy() if len(act.options) > 1 else net
            mark = len(rec_t)
            ok = child.tighten(ix[act.start], ix[act.end], hi, rec_t) and child.tighten(ix[act.end], ix[act.start], -lo, rec_t)
            if ok:
                choice[act.id] = agent
                assign(k + 1, child)
                del choice[act.id]
            elif progress:
                progress(remaining[k + 1])
            del rec_t[mark:]

    w0 = s_w.copy()
    assign(0, _Network(d0.copy(), w0, stats))
    stats.assignments_feasible = len(records)
    stats.components_feasible = sum(len(r.syncs) for r in records)
    stats.seconds = time.perf_counter() - t0
    if not records:
        raise InfeasiblePlanError(_no_component_reason(plan, stats), _example_cycle(plan))
    return CompiledPlan(plan, s, tuple(records), stats)


_Sync = tuple[dict[str, tuple[str, ...]], dict[tuple[int, int], float], tuple[tuple[int, ...], ...]]


def _feasible_orders(
    plan: Plan, seqs: Sequence[Sequence[Activity]], d: Matrix, stats: CompileStats
) -> list[tuple[tuple[int, ...], ...]]:
    """Every combination of one total order per agent (indices into ``seqs``) consistent with ``d``.

    A depth-first search over orders, agent by agent, on the exact APSP matrix alone: each
    ordering edge is added in O(n^2), and a prefix is dropped as soon as it is inconsistent or
    an activity still to place can no longer come after its last one.
    """
    ix = plan.index
    ends = [[(ix[a.start], ix[a.end]) for a in seq] for seq in seqs]
    out: list[tuple[tuple[int, ...], ...]] = []
    chosen: list[tuple[int, ...]] = []

    def extend(ai: int, seq: list[int], left: list[int], dd: Matrix) -> None:
        stats.search_nodes += 1
        if not left:
            chosen.append(tuple(seq))
            if ai + 1 == len(ends):
                out.append(tuple(chosen))
            else:
                extend(ai + 1, [], list(range(len(ends[ai + 1]))), dd)
            chosen.pop()
            return
        mine = ends[ai]
        for i in left:
            start, end = mine[i]
            child = dd
            if seq:
                child = dd.copy()
                if not add_edge_apsp(child, start, mine[seq[-1]][1], 0.0):
                    continue
            rest = [j for j in left if j != i]
            # each activity still to place must be able to start after this one ends
            if any(child[end, mine[j][0]] < -EPS for j in rest):
                continue
            extend(ai, [*seq, i], rest, child)

    extend(0, [], list(range(len(ends[0]))), d)
    return out


def _synchronize(plan: Plan, choice: Mapping[str, str], net: _Network, stats: CompileStats) -> list[_Sync]:
    """Every feasible synchronization of a full assignment, with its DBP record.

    Feasible orders are found first on the APSP matrix alone; the DBP rules then run only down
    the tree of those orders, each shared prefix once.
    """
    ix = plan.index
    by_agent: dict[str, list[Activity]] = {a: [] for a in plan.agents}
    for act in plan.activities:
        by_agent[choice[act.id]].append(act)
    agents = [a for a in plan.agents if len(by_agent[a]) > 1]
    fixed = {a: tuple(x.id for x in by_agent[a]) for a in plan.agents if len(by_agent[a]) <= 1}
    pool: dict[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]] = {}

    def interned(groups: tuple[tuple[int, ...], ...]) -> tuple[tuple[int, ...], ...]:
        return pool.setdefault(groups, groups)

    if not agents:
        return [(dict(fixed), {}, interned(simultaneous_groups(net.d)))]
    seqs = [by_agent[a] for a in agents]
    feasible = _feasible_orders(plan, seqs, net.d, stats)
    out: list[_Sync] = []
    record: list[Edge] = []

    def replay(ai: int, pos: int, group: list[tuple[tuple[int, ...], ...]], state: _Network) -> None:
        if ai == len(agents):
            orders = {a: tuple(seqs[k][i].id for i in group[0][k]) for k, a in enumerate(agents)}
            out.append(({**fixed, **orders}, _dedupe(record), interned(simultaneous_groups(state.d))))
            return
        if pos == len(seqs[ai]):
            replay(ai + 1, 0, group, state)
            return
        branches: dict[int, list[tuple[tuple[int, ...], ...]]] = {}
        for combo in group:
            branches.setdefault(combo[ai][pos], []).append(combo)
        for i, sub in branches.items():
            child = state.copy() if len(branches) > 1 else state
            mark = len(record)
            if pos > 0:
                prev = seqs[ai][sub[0][ai][pos - 1]]
                act = seqs[ai][i]
                # t(act.start) - t(prev.end) >= 0, i.e. edge act.start -> prev.end of weight 0
                if not child.tighten(ix[act.start], ix[prev.end], 0.0, record):
                    raise ChaskiError("internal: an order found feasible turned inconsistent")
            replay(ai, pos + 1, sub, child)
            del record[mark:]

    if feasible:
        replay(0, 0, feasible, net)
    return out


def _refactor(
    agents: dict[str, str],
    l_t: dict[tuple[int, int], float],
    syncs: list[_Sync],
) -> AssignmentRecord:
    """Move every constraint that all synchronizations share into L(T_i) (Figure 5, lines 8-16)."""
    common = dict(syncs[0][1])
    for _, rec, _ in syncs[1:]:
        common = {k: w for k, w in common.items() if rec.get(k) == w}
        if not common:
            break
    for k, w in common.items():
        if w < l_t.get(k, math.inf):
            l_t[k] = w
    sync_records = tuple(
        SyncRecord(orders, EdgeList({k: w for k, w in rec.items() if k not in common}), groups) for orders, rec, groups in syncs
    )
    return AssignmentRecord(agents, EdgeList(l_t), sync_records)


def _no_component_reason(plan: Plan, stats: CompileStats) -> str:
    return (
        f"infeasible: no task assignment has a feasible synchronization "
        f"({stats.assignments_total} assignments; {stats.assignments_total - stats.assignments_temporal} "
        f"temporally inconsistent, {stats.assignments_temporal} with no valid order of each agent's activities)"
    )


def _example_cycle(plan: Plan) -> NegativeCycle | None:
    """Where the plan leaves no choice of agent, the conflict of its one assignment, if temporal."""
    if plan.assignment_count() != 1:
        return None
    agents = {a.id: next(iter(a.options)) for a in plan.activities}
    edges = component_edges(plan, agents, {})
    return find_negative_cycle(len(plan.events), edges, plan.events)
