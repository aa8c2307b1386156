"""FAST-MAP-DISPATCH: one dispatcher per agent over its own copy of S and L(T, C).

Shah, Conrad & Williams (ICAPS 2009), Figures 7-8. Each dispatcher is a pure state machine:
time and messages come in, messages to broadcast and robot commands go out; it never reads a
clock, sleeps or spawns a thread, so the ROS node, the simulation and the benchmarks share it.

A *candidate* is a feasible (task assignment T_i, synchronization y) pair, a leaf of the
compiled record trie. Every candidate's dispatchable network is S tightened by the records on
its path; the bounds that executions propagate are kept in one vector for S and one slot per
(event, trie node), and folded along the paths on demand, so an execution costs O(n) plus the
record edges incident to the executed event, never a pass over every candidate's network.

Enablement. An event waits for every event its candidate network orders at or before it (an
edge of weight <= 0; a robot's activity end can never be forced to happen "now"); an
activity start also waits for the end of the agent's previous activity in y. Events that a
candidate forces to one instant (a hand-over) execute together, as one group.

Claims (the rule every agent applies to the same claims, so all end with the same history).
An agent that wants to execute a group at time t broadcasts a claim at least D (the settle
interval) before t. Assumption: clocks agree and every message reaches every live agent in
less than D. Then at time t each agent holds every claim for times <= t, and resolves them in
the order (time, loss claims first, larger score first, the claimer's rank in the plan's
agent list, the events): a claim is granted iff, given everything granted before it, some
candidate allows it (agents, enablement, windows, simultaneity, no deadline already missed)
and it keeps every promise made to a running robot (below).
A granted claim is an execution, applied by every agent at once; the performer also
broadcasts an Execution message, which peers apply exactly once if they missed the claim.

Agent loss. A peer silent for longer than the timeout is claimed lost (a LossClaim, resolved
like any claim); every candidate that needs it for unexecuted work is dropped.

Policy. Each agent executes as early as the windows allow; among several groups it could claim
now, the policy picks one (default: the one that keeps the most candidates alive).

D-aware windows (no dead ends from the settle interval). Every claim needs D of notice, so an
event that waits for an event of another claim comes at least D after it; only an event that
rides along in the same claim (same group, a free event, an instantaneous start) costs nothing.
Each candidate's windows are propagated over its whole network with every such precedence
tightened to D (``d_bounds``, transitively, not one step). The precedences are exactly those
enablement waits for: edges of weight <= 0, and an activity start after the end of its agent's
previous activity in y, even where the network implies that order instead of holding it as an
edge. A candidate whose D-aware windows cross is *doomed*: no sequence of claims can finish it.
Options, scores and robot finish windows use only D-aware windows of candidates that are not
doomed, and a group whose every candidate needs it claimed now (the next claim round would be
past its D-aware deadline) is claimed first. A granted claim carries every milestone it
completes (``_ride_along``, decided alike by every agent at resolution), so a milestone costs
no claim of its own, as the D-aware windows count. ``start`` fails at once, naming the largest
settle interval that would work, if every candidate is doomed before the epoch.

Promises to running robots (``_promise``, ``grantable``). Starting X at s commands its robot
"be done within [lo, hi]"; every agent computes that window from the same history, so each
knows what every running robot was promised (``promises``); it never changes while X runs.
The robot may be done at any f in [lo, hi]; X's end is then claimed at f + D, or up to f + 2D
at a hand-over, where the partner's Ready is still on its way: at tau_X in [lo + D, hi + lag].
A *witness* is a live candidate, not doomed, whose D-aware window of each running end x_j holds
[lo_j + D, hi_j + lag_j], and in which, for each two running ends of different claims,
hi_j + lag_j - lo_i - D <= dist(x_i, x_j) (distances in its D-tightened network, ``_dist``).
Invariant: after every granted claim some witness exists. Grant rule: a claim (E, tau) is
granted iff some candidate allows it and one of those is a witness for the promises not ended
by E with E fixed at tau: tau inside its D-aware windows of E, tau + dist(e, x_j) >= hi_j + lag_j
and tau - dist(x_j, e) <= lo_j + D for every e in E and running x_j, and, if E starts an
activity, a non-empty window left for that robot; the options an agent considers (and scores)
are filtered by the same test (``_room``), so it makes no claim it expects to be rejected.
Proof sketch. Fixing E at tau changes the bounds of a pending event only along paths through E
(paths through events executed before are in the D-aware bounds already), so the test is the
witness condition on the state after the claim: a granted claim keeps a witness. A start
chooses its promise among the candidates the test found, which become its witnesses; an end
only drops a promise, and the witnesses of the others stay. By the decomposability of minimal
STNs (a partial assignment that satisfies every pairwise bound extends to a whole schedule),
the unary and pairwise conditions make every joint finish of the running robots inside their
windows extend to a schedule of the witness's D-tightened network, hence (A2) to a sequence of
claims: no finish time in a promised window is a dead end. A robot done at f claims its end at
f + D, and the witness allows exactly that. Assumptions: (A1) the settle assumption above, so
all agents resolve the same claims in the same order; (A2) the D-aware model is exact for a
candidate that is not doomed: every precedence that costs a claim costs D and no more, an
activity's end is claimable once its robot is done (no other pending event before it), and a
milestone rides in its last predecessor's claim; (A3) robots are done inside their windows. A
claim missed (outside A1) and applied from the performer's Execution may leave no witness:
then the test is off and the run goes on as best it can (logged).
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .baseline import ComponentSTNSet
from .compile import CompiledPlan, EdgeList, plan_hash
from .errors import ChaskiError
from .plan import Plan
from .protocol import (
    Claim,
    Command,
    EndActivity,
    Execution,
    Heartbeat,
    LossClaim,
    Message,
    Ready,
    StartActivity,
)

__all__ = [
    "CandidateTable",
    "Dispatcher",
    "Option",
    "Policy",
    "Output",
    "DispatchStats",
    "keep_most_candidates",
    "TIME_EPS",
]

#: Tolerance on times at run time (sums of seconds; well above float noise, far below physics).
TIME_EPS = 1e-6

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class _CSR:
    """Edges grouped by an event: for event x, the ``owner`` node, the ``other`` event and ``w`` slices."""

    __slots__ = ("other", "owner", "ptr", "slot", "w")

    def __init__(self, n: int, key: IntArray, owner: IntArray, other: IntArray, w: FloatArray, slot: IntArray) -> None:
        order = np.argsort(key, kind="stable")
        self.ptr = np.searchsorted(key[order], np.arange(n + 1)).astype(np.int64)
        self.owner = owner[order]
        self.other = other[order]
        self.w = w[order]
        self.slot = slot[order]

    def row(self, x: int) -> tuple[IntArray, IntArray, FloatArray]:
        a, b = self.ptr[x], self.ptr[x + 1]
        return self.owner[a:b], self.other[a:b], self.w[a:b]

    def slots(self, x: int) -> IntArray:
        return self.slot[self.ptr[x] : self.ptr[x + 1]]


class _Bounds:
    """Where the trie keeps one event's bound (upper or lower), and how candidates read it.

    The bound of event y in node j is a slot; a candidate's bound is the tightest over the
    slots on its root-to-leaf path. The event's slots are one range [a, b) of the flat vector.
    ``levels`` folds each slot into its nearest slotted ancestor (top-down), then ``cand``
    picks, per candidate, its deepest slot (-1: none, which reads the "none" value).
    """

    __slots__ = ("a", "b", "cand", "levels")

    def __init__(self, a: int, b: int, levels: list[tuple[IntArray, IntArray]], cand: npt.NDArray[np.int32]) -> None:
        self.a, self.b = a, b
        self.levels = levels
        self.cand = cand

    def read(self, flat: FloatArray, tighter: np.ufunc, none: float) -> FloatArray:
        vals = np.empty(self.b - self.a + 1)
        vals[:-1] = flat[self.a : self.b]
        vals[-1] = none
        for idx, par in self.levels:
            vals[idx] = tighter(vals[idx], vals[par])
        out: FloatArray = vals[self.cand]
        return out


class CandidateTable:
    """A compiled plan laid out for dispatch; immutable, shareable between dispatchers.

    Candidates are the leaves of a trie of records (``nodes``: parent and edges, in preorder);
    a candidate's network is S tightened by the records on its path. Built from ICA-MAP's output
    (``from_compiled``) or from the component-STN baseline (``from_components``: one leaf per
    component under an empty root, carrying its whole network), so the same dispatcher code runs
    both and a latency ratio measures the encoding alone. Executing an event touches only the
    record edges incident to it, one bound slot each.
    """

    def __init__(
        self,
        plan: Plan,
        kind: str,
        s: FloatArray,
        nodes: Sequence[tuple[int, EdgeList]],
        candidates: Sequence[tuple[int, Mapping[str, str], Mapping[str, tuple[str, ...]], tuple[tuple[int, ...], ...]]],
        constraints: int,
    ) -> None:
        self.plan = plan
        self.kind = kind
        self.plan_hash = plan_hash(plan)
        self.constraints = constraints
        n = self.n = len(plan.events)
        self.events = plan.events
        self.index = plan.index
        self.agents = plan.agents
        self.rank = {a: i for i, a in enumerate(plan.agents)}
        acts = plan.activities
        self.activities = tuple(a.id for a in acts)
        self.act_index = {a.id: i for i, a in enumerate(acts)}
        self.act_of_event = np.full(n, -1, dtype=np.int64)
        self.start_ev = np.array([plan.index[a.start] for a in acts], dtype=np.int64)
        self.end_ev = np.array([plan.index[a.end] for a in acts], dtype=np.int64)
        self.is_start = np.zeros(n, dtype=bool)
        self.is_end = np.zeros(n, dtype=bool)
        for i, a in enumerate(acts):
            self.act_of_event[plan.index[a.start]] = i
            self.act_of_event[plan.index[a.end]] = i
        self.is_start[self.start_ev] = True
        #: [activity][agent rank] -> longest duration of that option (-inf: no such option)
        self.longest = np.array([[a.options[g][1] if g in a.options else -np.inf for g in plan.agents] for a in acts]).reshape(
            len(acts), len(plan.agents)
        )
        #: the same, shortest (+inf: no such option)
        self.shortest = np.array([[a.options[g][0] if g in a.options else np.inf for g in plan.agents] for a in acts]).reshape(
            len(acts), len(plan.agents)
        )
        self.is_end[self.end_ev] = True
        self.epoch = plan.index[plan.epoch]
        self.s = s.copy()
        np.fill_diagonal(self.s, np.inf)
        # an S-predecessor that S also orders after x is simultaneous with it, not before it
        self.s_pred = [np.flatnonzero((self.s[x] <= 0) & ~(self.s[:, x] <= 0)) for x in range(n)]
        self.s_pred_mask = np.zeros((n, n), dtype=bool)  # [x, y]: y is an S-predecessor of x
        for ev, preds in enumerate(self.s_pred):
            self.s_pred_mask[ev, preds] = True
        candidates = sorted(candidates, key=lambda c: c[0])  # leaves in preorder: subtrees are ranges
        self.K = len(candidates)
        keys: dict[tuple[str, ...], int] = {}
        self.assignments: list[dict[str, str]] = []
        for _, agents, _, _ in candidates:
            key = tuple(agents[x] for x in self.activities)
            if key not in keys:
                keys[key] = len(self.assignments)
                self.assignments.append(dict(agents))
        self.A = len(self.assignments)
        self.cand_assign = np.array([keys[tuple(c[1][x] for x in self.activities)] for c in candidates], dtype=np.int64)
        self.perf = np.array([[self.rank[a[x]] for x in self.activities] for a in self.assignments], dtype=np.int64).reshape(
            self.A, len(acts)
        )
        self.orders = [c[2] for c in candidates]
        self.perf_k = self.perf[self.cand_assign].T.copy()  # [activity, candidate] -> agent rank
        self.prev = np.full((len(acts), self.K), -1, dtype=np.int64)  # [activity, candidate]
        self.group = np.tile(np.arange(n, dtype=np.int64)[:, None], (1, self.K))  # [event, candidate]
        self.gsize = np.ones((n, self.K), dtype=np.int64)
        for k, (_, _, orders, groups) in enumerate(candidates):
            for seq in orders.values():
                for x, y in itertools.pairwise(seq):
                    self.prev[self.act_index[y], k] = self.act_index[x]
            for g in groups:
                for m in g:
                    self.group[m, k] = g[0]
                    self.gsize[m, k] = len(g)
        partners: list[set[int]] = [set() for _ in range(n)]
        for groups in {c[3] for c in candidates}:
            for g in groups:
                for m in g:
                    partners[m].update(y for y in g if y != m)
        #: events simultaneous with x in at least one candidate
        self.partners = [sorted(p) for p in partners]
        self._layout_trie(nodes, [c[0] for c in candidates])
        self._waits: dict[tuple[int, str], list[tuple[int, BoolArray]]] = {}
        self._reach: dict[int, list[tuple[int, FloatArray]]] = {}
        #: the dispatchers' D-aware bounds right after the epoch, per settle interval D
        self.d_cache: dict[float, tuple[FloatArray, FloatArray]] = {}
        self.claim_cache: dict[tuple[float, int], tuple[IntArray, FloatArray]] = {}
        self._subs: dict[bytes, tuple[CandidateTable, IntArray, IntArray]] = {}
        self._origin: tuple[CandidateTable, IntArray] | None = None  # (table, its candidates kept) if restricted

    def _layout_trie(self, nodes: Sequence[tuple[int, EdgeList]], leaves: Sequence[int]) -> None:
        counts = [len(e) for _, e in nodes]
        if sum(counts):
            own = np.repeat(np.arange(len(nodes), dtype=np.int64), counts)
            u = np.concatenate([e.u for _, e in nodes]).astype(np.int64)
            v = np.concatenate([e.v for _, e in nodes]).astype(np.int64)
            w = np.concatenate([e.w for _, e in nodes])
        else:
            own = u = v = np.zeros(0, dtype=np.int64)
            w = np.zeros(0)
        parent = np.array([p for p, _ in nodes], dtype=np.int64)
        self._layout(parent, own, u, v, w, np.asarray(leaves, dtype=np.int64))

    def _layout(self, parent: IntArray, own: IntArray, u: IntArray, v: IntArray, w: FloatArray, leaves: IntArray) -> None:
        """Index the trie (``parent`` per node in preorder, -1 for the root; edges by owner node)."""
        n, N = self.n, len(parent)
        self.N = N
        self._edges = (own, u, v, w)
        # node N is a sentinel above the root, so walks up the tree need no test
        self.parent = np.append(np.where(parent >= 0, parent, N), N).astype(np.int64)
        depth = np.zeros(N + 1, dtype=np.int64)
        below = np.arange(N) > 0
        while True:  # one pass per level, each over every node
            nxt = np.where(below, depth[self.parent[:N]] + 1, 0)
            if (nxt == depth[:N]).all():
                break
            depth[:N] = nxt
        self.cand_node = leaves
        self.depth = int(depth[self.cand_node].max()) if self.K else 0
        # the candidates below a node are a range of the preorder: [lo, hi)
        self.lo = np.full(N + 1, self.K, dtype=np.int64)
        self.hi = np.zeros(N + 1, dtype=np.int64)
        ks, cur = np.arange(self.K), self.cand_node
        for _ in range(self.depth + 1):
            np.minimum.at(self.lo, cur, ks)
            np.maximum.at(self.hi, cur, ks + 1)
            cur = self.parent[cur]
        # a slot per (bounded event, node): an edge u->v bounds v from above, u from below
        ub_key, ub_slot = np.unique(v * N + own, return_inverse=True)
        lb_key, lb_slot = np.unique(u * N + own, return_inverse=True)
        self.n_ub, self.n_lb = len(ub_key), len(lb_key)
        self._ub_slot_e, self._lb_slot_e = ub_slot.astype(np.int64), lb_slot.astype(np.int64)  # per edge
        self.out = _CSR(n, u, own, v, w, ub_slot.astype(np.int64))  # executing u tightens ub of v
        self.inc = _CSR(n, v, own, u, w, lb_slot.astype(np.int64))  # executing v tightens lb of u
        #: per event x, the (node, event) pairs x waits for through the records
        self.pred: list[tuple[IntArray, IntArray]] = []
        for x in range(n):
            o, z, wt = self.out.row(x)
            self.pred.append((o[wt <= 0], z[wt <= 0]))
        #: per event x, the events whose windows executing x can change (x, its S and record neighbours)
        self.touches = [
            sorted(
                {x}
                | set(np.flatnonzero(np.isfinite(self.s[x]) | np.isfinite(self.s[:, x])).tolist())
                | set(self.out.row(x)[1].tolist())
                | set(self.inc.row(x)[1].tolist())
            )
            for x in range(n)
        ]
        self.ub_of = [self._bounds(ub_key, x) for x in range(n)]
        self.lb_of = [self._bounds(lb_key, x) for x in range(n)]

    def restrict(self, keep: BoolArray) -> tuple[CandidateTable, IntArray, IntArray]:
        """The table of the candidates in ``keep`` alone, and where each of its bound slots was here.

        The trie is cut to the paths of those candidates; everything per candidate is sliced,
        nothing is recompiled. ``partners`` stay those of this table, so a dispatcher moved onto
        the restriction decides exactly as it would have here (``Dispatcher`` re-roots once few
        candidates are left: reads then cost what the live candidates cost). Returns the table and,
        per upper and per lower bound slot of it, the slot it was here. The last few are cached,
        so dispatchers of one process that prune alike share them.
        """
        key = keep.tobytes()
        hit = self._subs.get(key)
        if hit is not None:
            return hit
        ks = np.flatnonzero(keep)
        on = np.zeros(self.N + 1, dtype=bool)
        cur = self.cand_node[ks]
        for _ in range(self.depth + 1):
            on[cur] = True
            cur = self.parent[cur]
        on[self.N] = False
        old = np.flatnonzero(on)  # a subset of a preorder that is closed under parents is a preorder
        new_id = np.full(self.N + 1, -1, dtype=np.int64)
        new_id[old] = np.arange(len(old))
        own, u, v, w = self._edges
        sel = on[own]
        sub = copy.copy(self)
        sub.K = len(ks)
        sub.cand_assign = self.cand_assign[ks]
        sub.orders = [self.orders[k] for k in ks.tolist()]
        sub.perf_k = self.perf_k[:, ks].copy()
        sub.prev = self.prev[:, ks].copy()
        sub.group = self.group[:, ks].copy()
        sub.gsize = self.gsize[:, ks].copy()
        parent = np.where(self.parent[old] == self.N, -1, new_id[self.parent[old]])
        sub._layout(parent, new_id[own[sel]], u[sel], v[sel], w[sel], new_id[self.cand_node[ks]])
        # what was derived per candidate here holds there, column by column: ``cached`` cuts it
        # on first use (an event that only dropped candidates reached stays listed, with no
        # edge: infinite weights, empty masks)
        sub._waits, sub._reach, sub.claim_cache, sub.d_cache, sub._subs = {}, {}, {}, {}, {}
        sub._origin = (self, ks)
        ub_from = np.empty(sub.n_ub, dtype=np.int64)
        ub_from[sub._ub_slot_e] = self._ub_slot_e[sel]
        lb_from = np.empty(sub.n_lb, dtype=np.int64)
        lb_from[sub._lb_slot_e] = self._lb_slot_e[sel]
        if len(self._subs) >= 4:
            self._subs.pop(next(iter(self._subs)))
        hit = self._subs[key] = (sub, ub_from, lb_from)
        return hit

    def cached(self, name: str, key: Any) -> Any:
        """The entry ``key`` of the cache ``name`` (``_waits``, ``_reach``, ``claim_cache``), or,
        on a restricted table, the entry of the table it was cut from, cut to its candidates."""
        cache = getattr(self, name)
        hit = cache.get(key)
        if hit is None and self._origin is not None:
            parent, ks = self._origin
            up = parent.cached(name, key)
            if up is not None:
                hit = (up[0], up[1][:, ks]) if name == "claim_cache" else [(y, arr[ks]) for y, arr in up]
                cache[key] = hit
        return hit

    def _bounds(self, keys: IntArray, x: int) -> _Bounds:
        N = self.N
        a, b = np.searchsorted(keys, [x * N, (x + 1) * N])
        owners = keys[a:b] - x * N  # ascending: preorder
        pos = np.full(N + 1, -1, dtype=np.int64)
        pos[owners] = np.arange(len(owners))
        # nearest slotted proper ancestor of each slot
        cpar = np.full(len(owners), -1, dtype=np.int64)
        anc = self.parent[owners]
        for _ in range(self.depth + 1):
            hit = pos[anc]
            cpar = np.where((cpar < 0) & (hit >= 0), hit, cpar)
            anc = self.parent[anc]
        level = np.zeros(len(owners), dtype=np.int64)
        for _ in range(self.depth + 1):
            level = np.where(cpar >= 0, level[np.maximum(cpar, 0)] + 1, 0) if len(owners) else level
        levels = [(np.flatnonzero(level == d), cpar[level == d]) for d in range(1, int(level.max(initial=0)) + 1)]
        # each candidate's deepest slotted ancestor-or-self; -1 reads the "none" value
        cand = np.full(self.K, -1, dtype=np.int64)
        cur = self.cand_node.copy()
        if len(owners):
            for _ in range(self.depth + 1):
                hit = pos[cur]
                cand = np.where((cand < 0) & (hit >= 0), hit, cand)
                cur = self.parent[cur]
        return _Bounds(int(a), int(b), levels, cand.astype(np.int32))

    def expand(self, nodes: IntArray) -> BoolArray:
        """The candidates below any of ``nodes``."""
        diff = np.bincount(self.lo[nodes], minlength=self.K + 1) - np.bincount(self.hi[nodes], minlength=self.K + 1)
        out: BoolArray = np.cumsum(diff[:-1]) > 0
        return out

    def expand_min(self, nodes: IntArray, values: FloatArray) -> FloatArray:
        """Per candidate, the least of ``values`` over those of ``nodes`` on its path."""
        at = np.full(self.N + 1, np.inf)
        np.minimum.at(at, nodes, values)
        acc = np.full(self.K, np.inf)
        cur = self.cand_node
        for _ in range(self.depth + 1):
            np.minimum(acc, at[cur], out=acc)
            cur = self.parent[cur]
        return acc

    def path(self, k: int) -> set[int]:
        """The trie nodes on candidate ``k``'s path."""
        out = set()
        j = int(self.cand_node[k])
        while j != self.N:
            out.add(j)
            j = int(self.parent[j])
        return out

    def waits_in(self, x: int, k: int) -> list[int]:
        """The events ``x`` waits for in candidate ``k`` through its records (not S)."""
        owner, other, w = self.out.row(x)
        on = self.path(k)
        return [int(z) for o, z, wt in zip(owner, other, w, strict=True) if wt <= 0 and int(o) in on]

    def reaches(self, m: int) -> list[tuple[int, FloatArray]]:
        """The events ``m`` has an edge to, each with that edge's weight in every candidate (cached)."""
        hit: list[tuple[int, FloatArray]] | None = self.cached("_reach", m)
        if hit is not None:
            return hit
        weights: dict[int, FloatArray] = {}
        for y in np.flatnonzero(np.isfinite(self.s[m])).tolist():
            weights[y] = np.full(self.K, self.s[m, y])
        owner, other, w = self.out.row(m)
        for y in np.unique(other).tolist():
            sel = other == y
            rec = self.expand_min(owner[sel], w[sel])
            weights[y] = np.minimum(weights[y], rec) if y in weights else rec
        out = sorted(weights.items())
        self._reach[m] = out
        return out

    def waits_for(self, y: int) -> list[tuple[int, BoolArray]]:
        """The events ``y`` waits for through the records, each with its candidates (cached)."""
        owner, other, w = self.out.row(y)
        return self._precedences(y, "before", owner[w <= 0], other[w <= 0])

    def waited_by(self, x: int) -> list[tuple[int, BoolArray]]:
        """The events that wait for ``x`` through the records, each with its candidates (cached)."""
        owner, other, w = self.inc.row(x)
        return self._precedences(x, "after", owner[w <= 0], other[w <= 0])

    def _precedences(self, x: int, side: str, owner: IntArray, other: IntArray) -> list[tuple[int, BoolArray]]:
        key = (x, side)
        hit: list[tuple[int, BoolArray]] | None = self.cached("_waits", key)
        if hit is None:
            hit = [(z, self.expand(owner[other == z])) for z in np.unique(other).tolist()]
            self._waits[key] = hit
        return hit

    @classmethod
    def from_compiled(cls, compiled: CompiledPlan) -> CandidateTable:
        """The compact encoding: S, then the record trie (L(T_i) and L(T_i, C_y) share its paths)."""
        cands = [(y.node, a.agents, y.orders, y.simultaneous) for a in compiled.assignments for y in a.syncs]
        return cls(
            compiled.plan,
            "compact",
            compiled.s_matrix(),
            [(x.parent, x.edges) for x in compiled.nodes],
            cands,
            compiled.constraints_compact,
        )

    @classmethod
    def from_components(cls, comps: ComponentSTNSet) -> CandidateTable:
        """The baseline: one whole minimal dispatchable network per candidate, nothing shared."""
        nodes: list[tuple[int, EdgeList]] = [(-1, EdgeList())]
        cands = []
        for c in comps.components:
            cands.append((len(nodes), c.agents, c.orders, c.simultaneous))
            nodes.append((0, c.network))
        n = len(comps.plan.events)
        return cls(comps.plan, "component_stn", np.full((n, n), np.inf), nodes, cands, comps.constraints)


@dataclass(frozen=True)
class Option:
    """A group this agent could claim: its events and performers, the earliest time, and the score."""

    events: tuple[int, ...]
    performers: tuple[str, ...]
    time: float
    score: int


Policy = Callable[[Sequence[Option]], Option | None]


def keep_most_candidates(options: Sequence[Option]) -> Option | None:
    """Default policy: the option that keeps the most candidates alive, then the earliest, then by event."""
    return min(options, key=lambda o: (-o.score, o.time, o.events), default=None)


@dataclass
class Output:
    """What one call of the dispatcher produced."""

    messages: list[Message] = field(default_factory=list)
    commands: list[Command] = field(default_factory=list)
    wake_at: float | None = None


@dataclass
class DispatchStats:
    """Counters of what came in and what was done with it."""

    claims_sent: int = 0
    claims_granted: int = 0
    claims_rejected: int = 0
    late_claims: int = 0
    duplicates: int = 0
    foreign: int = 0
    malformed: int = 0
    divergences: int = 0
    executions_from_peers: int = 0
    confirmations: int = 0  # a peer's Execution of what this agent had already applied from the claim
    reroots: int = 0  # moves onto the table of the live candidates (``CandidateTable.restrict``)


_Pending = tuple[tuple[Any, ...], Claim | LossClaim]


@dataclass(frozen=True)
class _Kept:
    """What keeping one promise needs, per candidate: the D-aware distances [event, candidate] to and
    from the activity's end, the candidates they were computed for (its witnesses when it was made),
    and how long after its robot is done the end is claimed at the latest (D, or 2D for a hand-over)."""

    to: FloatArray
    fr: FloatArray
    keep: BoolArray
    lag: FloatArray

    def cut(self, cols: IntArray) -> _Kept:
        return _Kept(self.to[:, cols], self.fr[:, cols], self.keep[cols], self.lag[cols])


def _all_doomed(bounds: tuple[FloatArray, FloatArray]) -> bool:
    """Whether every candidate's D-aware windows cross somewhere."""
    e, lt = bounds
    return bool((e > lt + TIME_EPS).any(axis=0).all())


class Dispatcher:
    """FAST-MAP-DISPATCH for one agent. Call ``start``, then ``on_message``, ``on_robot_done`` and
    ``tick`` with the current time; act on the returned messages and commands; call ``tick``
    again no later than ``wake_at``.
    """

    def __init__(
        self,
        table: CandidateTable,
        agent: str,
        settle: float = 0.05,
        heartbeat: float = 0.5,
        loss_timeout: float = 2.0,
        policy: Policy = keep_most_candidates,
        reroot: float = 0.25,
    ) -> None:
        if agent not in table.rank:
            raise ChaskiError(f"agent {agent!r} is not in the plan's agents {list(table.agents)}")
        if settle < 100 * TIME_EPS or heartbeat <= 0 or loss_timeout <= heartbeat:
            # claims a hair apart must stay distinguishable from claims at the same time
            raise ChaskiError(f"need settle >= {100 * TIME_EPS:g} s, heartbeat > 0 and loss_timeout > heartbeat")
        self.table = t = table
        self.agent = agent
        self.me = t.rank[agent]
        self.settle = settle
        self.heartbeat = heartbeat
        self.loss_timeout = loss_timeout
        self.policy = policy
        #: move onto the table of the live candidates once at most this share of them is left (0: never)
        self.reroot = reroot
        n, k = t.n, t.K
        self.lb_s = np.full(n, -np.inf)
        self.ub_s = np.full(n, np.inf)
        self.lb_flat = np.full(t.n_lb, -np.inf)  # per (event, trie node) slot
        self.ub_flat = np.full(t.n_ub, np.inf)
        self.alive = np.ones(k, dtype=bool)
        self.time = np.full(n, np.nan)
        self.by = np.full(n, -1, dtype=np.int64)
        self.executed = np.zeros(n, dtype=bool)
        self.ready = np.zeros(n, dtype=bool)
        self.lost: set[str] = set()
        self.pending: list[_Pending] = []
        self.seen: set[tuple[str, int]] = set()
        self.last_heard: dict[str, float] = {}
        self.loss_claimed: set[str] = set()
        self.seq = 0
        self.my_claims: list[Claim] = []  # mine, not yet settled
        self.running: int | None = None  # activity index my robot is doing
        #: per running activity (any agent's): the finish window its robot was promised, and per
        #: candidate the D-aware distances to and from its end ([event, candidate], ``_dist``)
        #: with the candidates they were computed for (the promise's witnesses when it was made)
        self.promises: dict[int, tuple[float, float]] = {}
        self._pdist: dict[int, _Kept] = {}
        self._wit_cache: dict[frozenset[int], BoolArray] = {}  # until the next change of state
        self._scratch = False  # the helper that computes the bounds after the epoch makes no promises
        self.next_heartbeat = -math.inf
        self.failure: str | None = None
        self.log: list[str] = []
        self.stats = DispatchStats()
        self._enabled_cache: dict[tuple[int, tuple[int, ...]], BoolArray] = {}  # until the next execution
        # D-aware bounds (see ``d_bounds``): [event, candidate] earliest and latest, the executed
        # set they reflect, the columns worked on, and what is derived from them
        self._d_e: FloatArray | None = None
        self._d_lt: FloatArray | None = None
        self._d_done: BoolArray | None = None
        self._d_cols: IntArray | None = None
        self._d_doomed: tuple[bytes, BoolArray] | None = None
        self._d_plain: tuple[bytes, FloatArray, FloatArray] | None = None
        self._d_in: list[set[int]] | None = None
        self._d_stacks: dict[int, tuple[IntArray, FloatArray]] = {}  # claim stacks on the live columns
        self._window_cache: dict[int, tuple[FloatArray, FloatArray]] = {}
        self._resolved_through = -math.inf  # claims for times up to here are settled

    # ------------------------------------------------------------------ public interface

    @property
    def done(self) -> bool:
        return bool(self.executed.all())

    @property
    def finished(self) -> bool:
        return self.done or self.failure is not None

    def history(self) -> dict[str, tuple[float, str]]:
        """Executed events: name -> (time, agent)."""
        t = self.table
        return {t.events[x]: (float(self.time[x]), t.agents[int(self.by[x])]) for x in np.flatnonzero(self.executed)}

    def start(self, now: float) -> Output:
        """Begin dispatching at ``now`` (before the epoch, by at least the settle interval)."""
        for peer in self.table.agents:
            self.last_heard.setdefault(peer, now)
        base = self._d_base()  # the D-aware bounds after the epoch: computed before it, not during the run
        if self.table.K and _all_doomed(base):
            works = self._largest_settle()
            reason = (
                f"no schedule leaves the settle interval D = {self.settle:g} s between the claims that depend on"
                " each other: every candidate is doomed before the epoch; "
                + (f"the largest D that works is about {works:.6g} s" if works else "not even the smallest D works")
            )
            self.failure = reason
            self.log.append(f"FAILED: {reason}")
        return self.tick(now)

    def _largest_settle(self) -> float | None:
        """The largest settle interval (to about 0.1%) under which some candidate is not doomed."""
        t = self.table

        def works(d: float) -> bool:
            probe = Dispatcher(t, self.agent, d, self.heartbeat, max(self.loss_timeout, self.heartbeat * 2), self.policy, 0.0)
            ok = not _all_doomed(probe._d_base())
            t.d_cache.pop(d, None)  # a probe: not worth its memory
            return ok

        lo, hi = 100 * TIME_EPS, self.settle
        if not works(lo):
            return None
        while hi - lo > 1e-3 * hi:
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if works(mid) else (lo, mid)
        return lo

    def on_message(self, msg: object, now: float) -> Output:
        """Take a peer's message; foreign, malformed and duplicate ones are counted and dropped."""
        out = Output()
        if not self._admissible(msg):
            return self._finish(out, now)
        assert isinstance(msg, (Claim, Execution, Ready, Heartbeat, LossClaim))
        self.last_heard[msg.sender] = max(self.last_heard.get(msg.sender, now), now)
        if isinstance(msg, (Claim, LossClaim)):
            if (msg.sender, msg.seq) in self.seen:
                self.stats.duplicates += 1
            elif msg.time <= self._resolved_through + TIME_EPS:
                self.stats.late_claims += 1
                self.log.append(f"{now:.3f} late claim from {msg.sender} for {msg.time:.3f} dropped")
            else:
                self.seen.add((msg.sender, msg.seq))
                self._add_pending(msg)
        elif isinstance(msg, Ready):
            x = self.table.index[msg.event]
            if self.ready[x]:
                self.stats.duplicates += 1
            self.ready[x] = True
        elif isinstance(msg, Execution):
            self._on_execution(msg, now)
        return self.tick(now, out)

    def on_robot_done(self, activity: str, now: float) -> Output:
        """My robot finished the work of ``activity``: its end may now be claimed."""
        out = Output()
        t = self.table
        i = t.act_index.get(activity)
        if i is None or self.running != i:
            self.log.append(f"{now:.3f} robot reported {activity!r}, which it is not running; ignored")
            return self.tick(now, out)
        x = int(t.end_ev[i])
        if not self.ready[x]:
            self.ready[x] = True
            out.messages.append(Ready(self.agent, t.plan_hash, t.events[x], now))
        return self.tick(now, out)

    def tick(self, now: float, out: Output | None = None) -> Output:
        """Resolve due claims, watch peers and deadlines, and claim what this agent should do next."""
        out = out or Output()
        if self.failure is not None or self.done:
            return self._finish(out, now)
        self._maybe_reroot()
        self._resolve(now, out)
        if self.failure is None and not self.done:
            self._watch_peers(now, out)
            self._kill_overdue(now)
            if self.failure is None:
                self._decide(now, out)
        return self._finish(out, now)

    # ------------------------------------------------------------------ state of candidates

    def window(self, x: int) -> tuple[FloatArray, FloatArray]:
        """Per-candidate [lb, ub] of event ``x`` (dead candidates included)."""
        hit = self._window_cache.get(x)
        if hit is not None:
            return hit
        t = self.table
        lb = np.maximum(self.lb_s[x], t.lb_of[x].read(self.lb_flat, np.maximum, -np.inf))
        ub = np.minimum(self.ub_s[x], t.ub_of[x].read(self.ub_flat, np.minimum, np.inf))
        self._window_cache[x] = (lb, ub)
        return lb, ub

    def group_window(self, x: int) -> tuple[FloatArray, FloatArray]:
        """Per-candidate window of ``x`` together with the events it must be simultaneous with."""
        t = self.table
        lb, ub = self.window(x)
        for y in t.partners[x]:
            same = t.group[y] == t.group[x]
            lb_y, ub_y = self.window(y)
            lb = np.where(same, np.maximum(lb, lb_y), lb)
            ub = np.where(same, np.minimum(ub, ub_y), ub)
        return lb, ub

    def enabled(self, x: int, extra: Sequence[int] = ()) -> BoolArray:
        """Candidates in which ``x`` has every predecessor executed (``extra`` counted as executed)."""
        key = (x, tuple(sorted(set(extra) - {x}))) if extra else (x, ())
        hit = self._enabled_cache.get(key)
        if hit is not None:
            return hit
        t = self.table
        done = self.executed
        if extra:
            done = done.copy()
            done[list(extra)] = True
        en: BoolArray
        if not done[t.s_pred[x]].all():
            en = np.zeros(t.K, dtype=bool)
        else:
            owner, other = t.pred[x]
            blocked = owner[~done[other]]
            en = ~t.expand(blocked) if blocked.size else np.ones(t.K, dtype=bool)
            act = int(t.act_of_event[x])
            if t.is_start[x]:
                prev = t.prev[act]
                has = prev >= 0
                en &= ~has | done[t.end_ev[np.where(has, prev, 0)]]
            elif t.is_end[x]:
                en &= bool(done[t.start_ev[act]])
        self._enabled_cache[key] = en
        return en

    def enabled_windows(self) -> dict[int, tuple[float, float]]:
        """E with W_E: every event enabled in some live candidate, with the union of its windows there."""
        out: dict[int, tuple[float, float]] = {}
        for x in self.frontier():
            m = self.alive & self.enabled(x, self.table.partners[x])
            if m.any():
                lb, ub = self.window(x)
                out[x] = (float(lb[m].min()), float(ub[m].max()))
        return out

    def performer_ok(self, x: int, agent: int) -> BoolArray:
        act = int(self.table.act_of_event[x])
        if act < 0:
            return np.ones(self.table.K, dtype=bool)
        ok: BoolArray = self.table.perf_k[act] == agent
        return ok

    def frontier(self) -> list[int]:
        """Unexecuted events whose predecessors in S are all executed (a superset of the enabled ones)."""
        t = self.table
        waiting = (t.s_pred_mask & ~self.executed).any(axis=1)  # one pass, not one test per event
        out: list[int] = np.flatnonzero(~self.executed & ~waiting).tolist()
        return out

    def batch_mask(self, events: Sequence[int], performers: Sequence[int], time: float) -> BoolArray:
        """Candidates allowing all of ``events`` (each by its performer) at the one instant ``time``.

        Unlike a claim's group, the batch may hold several groups and events in any order; the
        edges among its events are checked directly, as one-step propagation would have.
        """
        t = self.table
        if self.executed[list(events)].any():
            return np.zeros(t.K, dtype=bool)
        batch = set(events)
        m = self.alive.copy()
        for x, p in zip(events, performers, strict=True):
            lb, ub = self.window(x)
            m &= self.performer_ok(x, p) & self.enabled(x, list(batch - {x}))
            m &= (lb <= time + TIME_EPS) & (time <= ub + TIME_EPS)
            for y in t.partners[x]:
                if y not in batch:
                    m &= t.group[y] != t.group[x]
            inner = [y for y in events if y != x]
            if not inner:
                continue  # a batch of one: no edges among its events to check
            if (t.s[x, inner] < -TIME_EPS).any():
                return np.zeros(t.K, dtype=bool)
            owner, other, w = t.out.row(x)
            hit = np.isin(other, inner) & (w < -TIME_EPS)
            if hit.any():
                m &= ~t.expand(owner[hit])
        return m

    # ------------------------------------------------------------------ claims

    def _admissible(self, msg: object) -> bool:
        t = self.table
        if not isinstance(msg, (Claim, Execution, Ready, Heartbeat, LossClaim)):
            self.stats.malformed += 1
            self.log.append(f"dropped a message of unknown type {type(msg).__name__}")
            return False
        if msg.plan != t.plan_hash:
            self.stats.foreign += 1
            self.log.append(f"dropped a message from {msg.sender!r} for another plan ({msg.plan[:19]})")
            return False
        if msg.sender not in t.rank or msg.sender == self.agent or msg.sender in self.lost:
            self.stats.malformed += 1
            self.log.append(f"dropped a message from unknown, lost or own sender {msg.sender!r}")
            return False
        if not isinstance(msg.time, (int, float)) or not math.isfinite(msg.time):
            self.stats.malformed += 1
            return False
        bad = False
        if isinstance(msg, Claim):
            bad = (
                not msg.events
                or len(msg.events) != len(msg.performers)
                or any(e not in t.index for e in msg.events)
                or any(p not in t.rank for p in msg.performers)
                or len(set(msg.events)) != len(msg.events)
            )
        elif isinstance(msg, (Execution, Ready)):
            bad = msg.event not in t.index or (isinstance(msg, Execution) and msg.agent not in t.rank)
        elif isinstance(msg, LossClaim):
            bad = msg.lost not in t.rank
        if bad:
            self.stats.malformed += 1
            self.log.append(f"dropped a malformed {type(msg).__name__} from {msg.sender}")
        return not bad

    def _add_pending(self, claim: Claim | LossClaim) -> None:
        if isinstance(claim, LossClaim):
            key: tuple[Any, ...] = (claim.time, 0, 0, self.table.rank[claim.sender], (claim.lost,))
        else:
            key = (claim.time, 1, -claim.score, self.table.rank[claim.sender], claim.events)
        self.pending.append((key, claim))

    def _resolve(self, now: float, out: Output) -> None:
        due = sorted((p for p in self.pending if p[0][0] <= now + TIME_EPS), key=lambda p: p[0])
        if not due:
            return
        self.pending = [p for p in self.pending if p[0][0] > now + TIME_EPS]
        for _, claim in due:
            if self.failure is not None or self.done:
                break
            self._resolved_through = max(self._resolved_through, claim.time)
            if isinstance(claim, LossClaim):
                self._apply_loss(claim, out)
            else:
                self._grant_or_reject(claim, out)

    def _grant_or_reject(self, claim: Claim, out: Output) -> None:
        t = self.table
        mine = claim in self.my_claims
        if mine:
            self.my_claims.remove(claim)
        events = [t.index[e] for e in claim.events]
        performers = [t.rank[p] for p in claim.performers]
        valid = claim.sender in claim.performers and not any(p in self.lost for p in claim.performers)
        valid = valid and all(
            t.act_of_event[x] >= 0 or p == t.rank[claim.sender] for x, p in zip(events, performers, strict=True)
        )
        if valid and t.epoch in events:
            valid = abs(claim.time) <= TIME_EPS
        mask = np.zeros(t.K, dtype=bool)
        if valid:
            self._kill_overdue(claim.time)
            if self.failure is not None:
                return
            mask = self.grantable(events, performers, claim.time)
        if not mask.any():
            self.stats.claims_rejected += 1
            if mine:
                self.log.append(f"{claim.time:.3f} my claim for {', '.join(claim.events)} was not granted")
            return
        self.stats.claims_granted += 1
        events, performers, mask = self._ride_along(events, performers, claim.time, t.rank[claim.sender], mask)
        self._execute(events, performers, claim.time, mask, out)

    def _ride_along(
        self, events: list[int], performers: list[int], time: float, sender: int, mask: BoolArray
    ) -> tuple[list[int], list[int], BoolArray]:
        """A granted claim carries every milestone it completes: a free event whose predecessors are
        now all executed or in the claim rides along (by the claimer) wherever the grant rule allows
        it at the claim's time, as every agent decides alike. So a milestone always rides in the
        claim of its last predecessor, even where that claim could not know it would be the last
        (claims of two agents for one instant): the D-aware windows count on no claim of its own."""
        t = self.table
        grew = True
        while grew:
            grew = False
            for x in np.flatnonzero(~self.executed & (t.act_of_event < 0)).tolist():
                if x in events or not (self.executed[t.s_pred[x]] | np.isin(t.s_pred[x], events)).all():
                    continue
                trial, perf = [*events, x], [*performers, sender]
                m = self.grantable(trial, perf, time)
                if m.any():
                    events, performers, mask, grew = trial, perf, m, True
        return events, performers, mask

    def _execute(self, events: Sequence[int], performers: Sequence[int], time: float, mask: BoolArray, out: Output) -> None:
        t = self.table
        self.alive = mask
        self._enabled_cache.clear()
        for x, p in zip(events, performers, strict=True):
            self.executed[x] = True
            self.time[x] = time
            self.by[x] = p
            self._propagate(x, time)
            for y in t.touches[x]:  # only the windows x's edges bound have changed
                self._window_cache.pop(y, None)
        self._maybe_reroot()
        t = self.table
        mine = [x for x, p in zip(events, performers, strict=True) if p == self.me]
        for x in mine:
            out.messages.append(Execution(self.agent, t.plan_hash, t.events[x], time, self.agent))
        # every agent keeps every robot's promise: computed here, alike, from the same history
        ends = {int(t.act_of_event[x]) for x in events if t.is_end[x]}
        for act in ends:
            self.promises.pop(act, None)
            self._pdist.pop(act, None)
        self._wit_cache.clear()
        if not self._scratch:
            for act in sorted({int(t.act_of_event[x]) for x in events if t.is_start[x]} - ends):
                self._promise(act, time)
        started = [int(t.act_of_event[x]) for x in mine if t.is_start[x]]
        ended = [int(t.act_of_event[x]) for x in mine if t.is_end[x]]
        for act in ended:
            if act not in started:
                self.running = None
                out.commands.append(EndActivity(t.activities[act], time))
        for act in started:
            if act in ended:  # instantaneous here: begun and finished at one instant
                out.commands.append(StartActivity(t.activities[act], time, time, time))
                out.commands.append(EndActivity(t.activities[act], time))
        for act in started:
            if act not in ended:
                self.running = act
                lo, hi = self.promises.get(act, (time, time))
                out.commands.append(StartActivity(t.activities[act], time, lo, hi))

    def _maybe_reroot(self) -> None:
        """Move onto the table of the live candidates once few are left (``CandidateTable.restrict``).

        Every read gathers over the table's candidates, dead or alive: after a few executions on
        a large plan most of that work is for candidates long dropped. The move keeps every live
        candidate's bounds, so what this dispatcher decides does not change, only what it costs.
        """
        t = self.table
        live = int(self.alive.sum())
        if not 0 < live <= self.reroot * t.K or live == t.K:
            return
        sub, ub_from, lb_from = t.restrict(self.alive)
        cols = np.flatnonzero(self.alive)
        self.ub_flat = self.ub_flat[ub_from]
        self.lb_flat = self.lb_flat[lb_from]
        if self._d_e is not None and self._d_lt is not None:
            self._d_e, self._d_lt = self._d_e[:, cols], self._d_lt[:, cols]
            self._d_cols = np.arange(sub.K)
        self._d_doomed = self._d_plain = self._d_in = None
        self._d_stacks = {}
        self._pdist = {j: p.cut(cols) for j, p in self._pdist.items()}
        self._wit_cache.clear()
        self._enabled_cache.clear()
        self._window_cache.clear()
        self.alive = np.ones(sub.K, dtype=bool)
        self.table = sub
        self.stats.reroots += 1

    def _finish_bounds(self, act: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Per candidate, the earliest and the latest time the robot doing ``act`` may be done.

        Its end is claimed one settle interval after the robot is done, inside the end's D-aware
        window (which already holds what must follow the end: the next activity a claim later, a
        milestone in the same claim, see ``_ride_along``). Where the end is a hand-over, simultaneous
        with the end of another agent's activity, the claim also waits for that agent's Ready
        message (less than D on the way): one settle interval more, on both sides.
        """
        t = self.table
        x = int(t.end_ev[act])
        lb, ub = self.group_window(x)
        d_lo, d_hi, _ = self.d_bounds()
        lb, ub = np.maximum(lb, d_lo[x]), np.minimum(ub, d_hi[x])
        lag = np.full(t.K, self.settle)
        for y in t.partners[x]:
            b = int(t.act_of_event[y])
            if t.is_end[y] and b != act:
                lag = np.where((t.group[y] == t.group[x]) & (t.perf_k[b] != t.perf_k[act]), 2 * self.settle, lag)
        return lb - lag, ub - lag, lag

    def _propagate(self, x: int, time: float) -> None:
        """One-step propagation of ``x`` at ``time`` through S and the record edges incident to ``x``."""
        t = self.table
        np.minimum(self.ub_s, time + t.s[x], out=self.ub_s)
        np.maximum(self.lb_s, time - t.s[:, x], out=self.lb_s)
        # one slot per (event, node) edge of x: plain fancy indexing, no duplicates to combine
        sl, w = t.out.slots(x), t.out.row(x)[2]
        self.ub_flat[sl] = np.minimum(self.ub_flat[sl], time + w)
        sl, w = t.inc.slots(x), t.inc.row(x)[2]
        self.lb_flat[sl] = np.maximum(self.lb_flat[sl], time - w)
        # an executed event sits exactly at its time in every candidate that kept it
        self.lb_s[x] = self.ub_s[x] = time

    def _kill_overdue(self, time: float) -> None:
        """Drop candidates in which an enabled event's deadline is already behind ``time``."""
        dead = np.zeros(self.table.K, dtype=bool)
        late: list[tuple[float, int]] = []
        for x in self.frontier():
            _, ub = self.window(x)
            over = self.enabled(x, self.table.partners[x]) & (ub < time - TIME_EPS) & self.alive
            if over.any():
                dead |= over
                late.append((float(ub[over].max()), x))
        if late:
            latest, x = max(late)
            reason = (
                f"{self.table.events[x]} can no longer be executed in time: its latest deadline {latest:.9g} is before {time:.9g}"
            )
            self._set_alive(self.alive & ~dead, reason)

    def _set_alive(self, alive: BoolArray, reason: str) -> None:
        if not alive.any() and self.failure is None:
            self.failure = reason
            self.log.append(f"FAILED: {reason}")
        self.alive = alive
        self._enabled_cache.clear()
        self._wit_cache.clear()

    def _apply_loss(self, claim: LossClaim, out: Output) -> None:
        t = self.table
        if claim.lost in self.lost or claim.lost == self.agent:
            return
        self.lost.add(claim.lost)
        r = t.rank[claim.lost]
        needs = np.zeros(t.K, dtype=bool)
        unfinished = [i for i in range(len(t.activities)) if not self.executed[t.end_ev[i]]]
        for i in unfinished:
            needs |= t.perf_k[i] == r
        culprit = next((t.activities[i] for i in unfinished if (t.perf_k[i][self.alive] == r).all()), None)
        self.log.append(f"{claim.time:.3f} agent {claim.lost} declared lost (claimed by {claim.sender})")
        reason = f"agent {claim.lost} lost at {claim.time:.3f}: every remaining candidate needs it for unfinished work" + (
            f" (e.g. {culprit})" if culprit else ""
        )
        self._set_alive(self.alive & ~needs, reason)
        for j in [j for j in self.promises if int(self.by[t.start_ev[j]]) == r]:
            del self.promises[j], self._pdist[j]  # its robot is gone with it

    def _on_execution(self, msg: Execution, now: float) -> None:
        t = self.table
        x = t.index[msg.event]
        if self.executed[x]:
            if abs(self.time[x] - msg.time) > TIME_EPS or t.agents[int(self.by[x])] != msg.agent:
                self.stats.divergences += 1
                self.log.append(f"{now:.3f} DIVERGENCE: {msg.sender} says {msg.event} at {msg.time:.3f} by {msg.agent}")
            else:
                self.stats.confirmations += 1
            return
        if msg.time > self._resolved_through + TIME_EPS:
            return  # its claim is still due here and will be resolved in order
        mask = self.batch_mask([x], [t.rank[msg.agent]], msg.time)
        if mask.any():
            self.stats.executions_from_peers += 1
            self.log.append(f"{now:.3f} applied {msg.event} from {msg.sender}'s execution (its claim was missed)")
            self._execute([x], [t.rank[msg.agent]], msg.time, mask, Output())
        else:
            self.stats.divergences += 1
            self.log.append(f"{now:.3f} DIVERGENCE: cannot apply {msg.event} at {msg.time:.3f} by {msg.agent}")

    # ------------------------------------------------------------------ promises to running robots

    def grantable(self, events: Sequence[int], performers: Sequence[int], time: float) -> BoolArray:
        """The grant rule: the candidates allowing the claim (``batch_mask``), or none if granting it
        would leave no witness (``_witnesses``) for the finish windows promised to running robots."""
        mask = self.batch_mask(events, performers, time)
        if not mask.any():
            return mask
        room = self._room(events)
        if room is None:
            return mask
        w, a, b = room
        d_lo, d_hi, _ = self.d_bounds()
        ok = mask & w & (a <= time + TIME_EPS) & (time <= b + TIME_EPS)
        for x in events:  # the witness stays completable: the claim is inside its D-aware windows
            ok &= (d_lo[x] <= time + TIME_EPS) & (time <= d_hi[x] + TIME_EPS)
        return mask if ok.any() else np.zeros(self.table.K, dtype=bool)

    def _room(self, events: Sequence[int]) -> tuple[BoolArray, FloatArray, FloatArray] | None:
        """Which candidates stay witnesses when ``events`` are claimed, and when: per candidate the
        earliest and latest claim time that keep every promise (None: nothing to keep).

        Fixing an event e at tau caps the end x of a running activity at tau + dist(e, x) and
        floors it at tau - dist(x, e) (distances in the candidate's D-tightened network); the
        promise [lo, hi] needs x claimable anywhere in [lo + D, hi + lag] (lag: D, or 2D for a
        hand-over, see ``_finish_bounds``). An activity the claim
        starts needs a promise too: a window, however short, that the others leave its robot.
        """
        t = self.table
        starts = [int(t.act_of_event[x]) for x in events if t.is_start[x]]
        new = [j for j in starts if int(t.end_ev[j]) not in events]
        if not self.promises and not new:
            return None
        skip = frozenset(j for j in (int(t.act_of_event[x]) for x in events if t.is_end[x]) if j in self.promises)
        w = self._witnesses(skip)
        if not w.any():
            return None  # already broken (a missed claim, a peer's execution): nothing left to keep
        a = np.full(t.K, -np.inf)
        b = np.full(t.K, np.inf)
        ev = list(events)
        for j in sorted(self.promises):
            if j in skip:
                continue
            lo, hi = self.promises[j]
            p = self._pdist[j]
            np.maximum(a, hi + p.lag - p.to[ev].min(axis=0), out=a)
            np.minimum(b, lo + self.settle + p.fr[ev].min(axis=0), out=b)
        for j in new:
            # started at tau, the robot is done in [max(tau, L, tau + dmin - lag), min(H, tau + dmax - lag)]
            lo_j, hi_j, lag = self._window_for(j, skip)
            who = t.perf_k[j]
            dmin, dmax = t.shortest[j][who], t.longest[j][who]
            w = w & (lo_j <= hi_j + TIME_EPS)
            np.maximum(a, lo_j - dmax + lag, out=a)
            np.minimum(b, np.minimum(hi_j, hi_j - dmin + lag), out=b)
        return w, a, b

    def _witnesses(self, skip: frozenset[int] = frozenset()) -> BoolArray:
        """The live candidates, not doomed, that keep every promise but those of ``skip``, jointly.

        A candidate keeps the promise [lo, hi] of activity j if its robot may be done anywhere in
        it (``_finish_bounds``), so that j's end is claimed in [lo + D, hi + lag]; and jointly with
        another promise i if j's end may come that much after i's: hi_j + lag_j - lo_i - D at most
        dist(x_i, x_j) (the other way round is the same test from j's side). Ends of one group (a
        hand-over) are one claim: nothing to check between them.
        """
        hit = self._wit_cache.get(skip)
        if hit is not None:
            return hit
        t = self.table
        _, _, doomed = self.d_bounds()
        w = self.alive & ~doomed
        live = [j for j in sorted(self.promises) if j not in skip]
        for j in live:
            lo_j, hi_j = self.promises[j]
            early, late, _ = self._finish_bounds(j)
            pj = self._pdist[j]
            w &= pj.keep & (early <= lo_j + TIME_EPS) & (hi_j <= late + TIME_EPS)
            x = int(t.end_ev[j])
            for i in live:
                if i != j:
                    pi, xi = self._pdist[i], int(t.end_ev[i])
                    apart = pi.fr[x] >= hi_j + pj.lag - self.promises[i][0] - self.settle - TIME_EPS
                    w &= apart | (t.group[x] == t.group[xi])
        self._wit_cache[skip] = w
        return w

    def _promise(self, act: int, now: float) -> None:
        """The finish window promised to the robot that starts ``act`` at ``now`` (any agent's).

        Per candidate that keeps the promises made so far, the window its robot may finish in:
        from its earliest end less D (not before now) to its deadline, narrowed so that the end may
        come anywhere in it whenever the other running robots finish in theirs. The promise is the
        latest deadline any of them allows, from the earliest start those allow; the candidates
        whose windows hold it are its witnesses. Every agent computes the same from the same history.
        """
        t = self.table
        x = int(t.end_ev[act])
        base = self._witnesses()
        early, hi_k, lag = self._window_for(act, frozenset())
        lo_k = np.maximum(now, early)
        valid = base & (lo_k <= hi_k + TIME_EPS)
        if valid.any():
            hi = float(hi_k[valid].max())
            top = valid & (hi_k >= hi - TIME_EPS)
            lo = float(lo_k[top].min())
            keep = top & (lo_k <= lo + TIME_EPS)
        else:
            # no candidate keeps this promise with the others: the widest window, and no witness
            pool = base if base.any() else self.alive
            lo = max(now, float(early[pool].min())) if pool.any() else now
            hi = float(hi_k[pool].max()) if pool.any() else lo
            keep = np.zeros(t.K, dtype=bool)
            self.log.append(f"{now:.3f} no candidate can keep a finish window for {t.activities[act]} with the others")
        self.promises[act] = (lo, max(lo, hi))
        self._pdist[act] = _Kept(*self._dist(x, keep), keep, lag)
        self._wit_cache.clear()

    def _window_for(self, act: int, skip: frozenset[int]) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Per candidate, the earliest and latest the robot doing ``act`` may be done such that its end
        may come anywhere in between whenever the other running robots (but ``skip``) finish in their
        windows; and the lag of its end's claim after the robot is done (``_finish_bounds``)."""
        t = self.table
        x = int(t.end_ev[act])
        early, late, lag = self._finish_bounds(act)
        lo, hi = early.copy(), late.copy()
        for i in sorted(self.promises):
            if i in skip or i == act:
                continue
            lo_i, hi_i = self.promises[i]
            p = self._pdist[i]
            apart = t.group[x] != t.group[int(t.end_ev[i])]
            hi = np.where(apart, np.minimum(hi, lo_i + self.settle - lag + p.fr[x]), hi)
            lo = np.where(apart, np.maximum(lo, hi_i + p.lag - self.settle - p.to[x]), lo)
        return lo, hi, lag

    def _dist(self, x: int, keep: BoolArray) -> tuple[FloatArray, FloatArray]:
        """Per [event, candidate] (candidates of ``keep`` only, +inf elsewhere), the shortest path
        to ``x`` and from ``x`` in the candidate's D-tightened network over the pending events
        (``_claim_edges``; Bellman-Ford, both ways)."""
        t = self.table
        to = np.full((t.n, t.K), np.inf)
        fr = np.full((t.n, t.K), np.inf)
        cols = np.flatnonzero(keep)
        if not cols.size:
            return to, fr
        every = cols.size == t.K
        stacks: dict[int, tuple[IntArray, FloatArray]] = {}

        def stack(z: int) -> tuple[IntArray, FloatArray]:
            hit = stacks.get(z)
            if hit is None:
                ys, w = self._claim_stack(z)
                rows = np.flatnonzero(pending[ys])
                hit = stacks[z] = (ys[rows], w[rows] if every else w[np.ix_(rows, cols)])
            return hit

        pending = ~self.executed
        sub_to = np.full((t.n, cols.size), np.inf)
        sub_fr = np.full((t.n, cols.size), np.inf)
        sub_to[x] = sub_fr[x] = 0.0
        into = self._d_into()
        front, back = {x}, {x}
        rounds = int(pending.sum()) + 1
        while (front or back) and rounds > 0:
            rounds -= 1
            nxt: set[int] = set()
            for a in sorted(front):
                ys, w = stack(a)
                if ys.size:
                    cand = sub_fr[a] + w
                    hit = (cand < sub_fr[ys] - TIME_EPS).any(axis=1)
                    if hit.any():
                        sub_fr[ys[hit]] = np.minimum(sub_fr[ys[hit]], cand[hit])
                        nxt.update(ys[hit].tolist())
            front = nxt
            nxt = set()
            for z in sorted({z for a in back for z in into[a] if pending[z]}):
                ys, w = stack(z)
                if ys.size:
                    via = (w + sub_to[ys]).min(axis=0)
                    if (via < sub_to[z] - TIME_EPS).any():
                        np.minimum(sub_to[z], via, out=sub_to[z])
                        nxt.add(z)
            back = nxt
        to[:, cols] = sub_to
        fr[:, cols] = sub_fr
        return to, fr

    # ------------------------------------------------------------------ this agent's decisions

    def _watch_peers(self, now: float, out: Output) -> None:
        t = self.table
        if now >= self.next_heartbeat:
            out.messages.append(Heartbeat(self.agent, t.plan_hash, now))
            self.next_heartbeat = now + self.heartbeat
        for peer in t.agents:
            if peer == self.agent or peer in self.lost or peer in self.loss_claimed:
                continue
            if now - self.last_heard.get(peer, now) > self.loss_timeout:
                self.loss_claimed.add(peer)
                self.seq += 1
                claim = LossClaim(self.agent, t.plan_hash, self.seq, now + self.settle, peer)
                self._add_pending(claim)
                out.messages.append(claim)

    def options(self, now: float) -> list[Option]:
        """Groups this agent could claim, each at the earliest time its windows allow from ``now + D``."""
        t = self.table
        found: dict[tuple[int, ...], Option] = {}
        earliest = now + self.settle
        for x in self.frontier():
            if t.is_end[x] and not self.ready[x] and int(t.start_ev[t.act_of_event[x]]) not in t.partners[x]:
                continue
            m = self.alive & self.enabled(x, t.partners[x]) & self.performer_ok(x, self.me)
            if not m.any():
                continue
            for members, k0 in self.groups_of(x, m):
                option = self._option(members, k0, earliest)
                if option is not None and option.events not in found:
                    found[option.events] = option
        return list(found.values())

    def groups_of(self, x: int, mask: BoolArray) -> list[tuple[list[int], int]]:
        """The distinct ways (members and their performers) ``x`` is grouped in the candidates of ``mask``.

        Each comes with one candidate that has it.
        """
        t = self.table
        ks = np.flatnonzero(mask)
        if not ks.size:
            return []
        ps = t.partners[x]
        if not ps:
            return [([x], int(ks[0]))]
        rows = []
        for y in ps:
            act = int(t.act_of_event[y])
            who = t.perf_k[act, ks] + 1 if act >= 0 else 1
            rows.append(np.where(t.group[y, ks] == t.group[x, ks], who, 0))
        sig = np.stack(rows, axis=1)
        _, first = np.unique(sig, axis=0, return_index=True)
        return [(sorted([x, *(ps[j] for j in np.flatnonzero(sig[i]).tolist())]), int(ks[i])) for i in sorted(first.tolist())]

    def _option(self, members: list[int], k0: int, earliest: float) -> Option | None:
        """The group ``members`` as grouped in candidate ``k0``: earliest time from ``earliest`` and score."""
        t = self.table
        if any(self._waits_for_robot(y, members) for y in members):
            return None
        perf = [self._performer(y, k0) for y in members]
        if any(t.agents[p] in self.lost for p in perf):
            return None
        g = int(t.group[members[0], k0])
        d_lo, d_hi, doomed = self.d_bounds()
        # candidates no claim sequence can finish are no reason to choose anything, unless
        # nothing else is left (then the run fails on the first missed deadline, as it must)
        m = self.alive & ~doomed if (self.alive & ~doomed).any() else self.alive.copy()
        lo = np.full(t.K, -np.inf)
        hi = np.full(t.K, np.inf)
        for y, p in zip(members, perf, strict=True):
            others = [z for z in members if z != y]
            lb, ub = d_lo[y], d_hi[y]
            m &= self.performer_ok(y, p) & self.enabled(y, others)
            m &= (t.gsize[y] == len(members)) & (t.group[y] == g)
            np.maximum(lo, lb, out=lo)
            np.minimum(hi, ub, out=hi)
        room = self._room(members)
        if room is not None:  # the claims that would be granted: those that keep every promise
            w, a, b = room
            m &= w
            np.maximum(lo, a, out=lo)
            np.minimum(hi, b, out=hi)
        if t.epoch in members:
            if earliest > TIME_EPS:
                return None
            when = np.zeros(t.K)
        else:
            # the D-aware earliest time already leaves every later claim its settle interval, and
            # the witnesses keep every running robot's window: nothing else to hold back for
            when = np.maximum(lo, earliest)
        valid = m & (when <= hi + TIME_EPS)
        if not valid.any():
            return None
        tau = float(when[valid].min())
        score = int((valid & (when <= tau + TIME_EPS) & (tau <= hi + TIME_EPS)).sum())
        return Option(tuple(members), tuple(t.agents[p] for p in perf), tau, score)

    def _claim_edges(self, z: int) -> list[tuple[int, FloatArray]]:
        """``t.reaches(z)`` with every precedence that costs a claim tightened to at least D.

        An edge z -> y of weight w <= 0 puts y at or before z, so z waits for y; unless z comes
        in the same claim as y (same group, or z rides along: a free event or an instantaneous
        start), z is claimed after y executes, hence at least D later: w becomes min(w, -D).

        A start also waits for the end of its agent's previous activity in y (``enabled``), an
        edge of weight 0 that the candidate's network need not hold (it is dropped when other
        constraints imply it, e.g. start >= previous start + its longest duration): it costs D
        all the same, so it is added here, in the candidates whose y orders the two activities.
        """
        t = self.table
        act = int(t.act_of_event[z])
        if act < 0:
            rides: BoolArray | bool = True
        elif t.is_start[z]:
            rides = t.group[int(t.end_ev[act])] == t.group[z]
        else:
            rides = False
        weights = dict(t.reaches(z))
        if t.is_start[z]:
            prev = t.prev[act]
            for b in np.unique(prev[prev >= 0]).tolist():
                y = int(t.end_ev[b])
                w0 = weights.get(y, np.full(t.K, np.inf))
                weights[y] = np.where(prev == b, np.minimum(w0, 0.0), w0)
        out = []
        for y, w in sorted(weights.items()):
            wait = (w <= 0) & (t.group[y] != t.group[z]) & ~np.asarray(rides)
            out.append((y, np.where(wait, np.minimum(w, -self.settle), w)))
        return out

    def _claim_stack(self, z: int) -> tuple[IntArray, FloatArray]:
        """``_claim_edges(z)`` as one array of neighbours and one [neighbour, candidate] array (cached
        on the table per D, so the dispatchers of one process share it)."""
        cache = self.table.claim_cache
        hit: tuple[IntArray, FloatArray] | None = self.table.cached("claim_cache", (self.settle, z))
        if hit is None:
            out = self._claim_edges(z)
            ys = np.array([y for y, _ in out], dtype=np.int64)
            w = np.stack([w for _, w in out]) if out else np.zeros((0, self.table.K))
            hit = cache[(self.settle, z)] = (ys, w)
        return hit

    def d_bounds(self) -> tuple[FloatArray, FloatArray, BoolArray]:
        """D-aware windows: per [event, candidate] the earliest and latest time any claim can give it,
        and the candidates no claim sequence can finish any more ("doomed").

        The candidate's bounds propagated over its whole network with the tightened edges of
        ``_claim_edges`` (Bellman-Ford over the unexecuted events), so a chain of claims that each
        need D of notice is seen however long it is; a candidate whose windows cross is doomed.

        The epoch is always at 0, so the bounds right after it are the table's, for a given D:
        computed once, at ``start``. Then they are kept up to date over the live candidates only:
        an execution only adds constraints (an event fixed at its time, the windows it
        tightens), so the bounds before it stay valid and only what it changed is propagated.
        If an event came outside its bounds in some live candidate, they are recomputed.
        """
        t = self.table
        if not self.executed[t.epoch]:
            # before the epoch no event has a time: there is nothing for the bounds to add
            key = self.executed.tobytes()
            if self._d_plain is None or self._d_plain[0] != key:
                self._d_plain = (key, *self._windows())
            return self._d_plain[1], self._d_plain[2], np.zeros(t.K, dtype=bool)
        if self._d_e is None:
            base = self._d_base()
            self._d_e, self._d_lt = base[0].copy(), base[1].copy()
            self._d_done = np.zeros(t.n, dtype=bool)
            self._d_done[t.epoch] = True
            self._d_cols = np.arange(t.K)
        assert self._d_done is not None and self._d_e is not None and self._d_lt is not None
        if (self._d_done != self.executed).any():
            self._d_update()
        key = self.alive.tobytes()
        if self._d_doomed is None or self._d_doomed[0] != key:
            crossed = (self._d_e > self._d_lt + TIME_EPS).any(axis=0)
            self._d_doomed = (key, self.alive & crossed)
        return self._d_e, self._d_lt, self._d_doomed[1]

    def _d_base(self) -> tuple[FloatArray, FloatArray]:
        """The D-aware bounds just after the epoch, every candidate alive (cached on the table per D)."""
        t = self.table
        hit = t.d_cache.get(self.settle)
        if hit is None:
            scratch = Dispatcher(t, self.agent, self.settle, self.heartbeat, self.loss_timeout, self.policy, reroot=0.0)
            scratch._scratch = True
            scratch._execute([t.epoch], [self.me], 0.0, scratch.alive.copy(), Output())
            scratch._d_cols = np.arange(t.K)
            e, lt = scratch._d_reset()
            hit = t.d_cache[self.settle] = (e, lt)
        return hit

    def _windows(self) -> tuple[FloatArray, FloatArray]:
        """Every event's per-candidate window, stacked: [event, candidate] lower and upper bounds."""
        t = self.table
        lo = np.empty((t.n, t.K))
        hi = np.empty((t.n, t.K))
        for x in range(t.n):
            lo[x], hi[x] = self.window(x)
        return lo, hi

    def _d_reset(self) -> tuple[FloatArray, FloatArray]:
        """The D-aware bounds from scratch: the windows, propagated from every unexecuted event."""
        e, lt = self._d_e, self._d_lt = self._windows()
        self._d_done = self.executed.copy()
        self._d_doomed = None
        self._d_relax(set(np.flatnonzero(~self.executed).tolist()))
        return e, lt

    def _d_update(self) -> None:
        t = self.table
        e, lt, done, cols = self._d_e, self._d_lt, self._d_done, self._d_cols
        assert e is not None and lt is not None and done is not None and cols is not None
        if 2 * int(self.alive.sum()) < cols.size:  # work on the live candidates only
            cols = self._d_cols = np.flatnonzero(self.alive)
            self._d_stacks = {}
        new = np.flatnonzero(self.executed & ~done)
        for x in new.tolist():
            here = float(self.time[x])
            if ((e[x] > here + TIME_EPS) | (lt[x] < here - TIME_EPS))[self.alive].any():
                self._d_reset()  # a live candidate's bounds assumed otherwise: start again
                return
        later, earlier = set(), set()
        for x in sorted({y for z in new.tolist() for y in t.touches[z]}):
            lb, ub = self.window(x)
            lb, ub = lb[cols], ub[cols]
            if (lb > e[x, cols] + TIME_EPS).any():
                e[x, cols] = np.maximum(e[x, cols], lb)
                earlier.add(x)
            if (ub < lt[x, cols] - TIME_EPS).any():
                lt[x, cols] = np.minimum(lt[x, cols], ub)
                later.add(x)
        self._d_done = self.executed.copy()
        self._d_doomed = None
        self._d_relax(later, earlier)

    def _d_stack(self, z: int) -> tuple[IntArray, FloatArray]:
        """``_claim_stack(z)`` restricted to the columns being worked on."""
        cols = self._d_cols
        assert cols is not None
        if cols.size == self.table.K:
            return self._claim_stack(z)
        hit = self._d_stacks.get(z)
        if hit is None:
            ys, w = self._claim_stack(z)
            hit = self._d_stacks[z] = (ys, w[:, cols])
        return hit

    def _d_relax(self, later: set[int], earlier: set[int] | None = None) -> None:
        """Propagate over the claim edges among unexecuted events: latest times from the events in
        ``later`` (their latest time changed), earliest times from those in ``earlier`` (default:
        the same events). The two are separate shortest-path problems; only crossing joins them."""
        cols = self._d_cols
        assert self._d_e is not None and self._d_lt is not None and cols is not None
        every = cols.size == self.table.K
        e = self._d_e if every else self._d_e[:, cols]
        lt = self._d_lt if every else self._d_lt[:, cols]
        pending = ~self.executed
        into = self._d_into()
        down, up = set(later), set(later if earlier is None else earlier)
        rounds = int(pending.sum()) + 1  # a doomed candidate may cycle: Bellman-Ford's bound
        while (down or up) and rounds > 0:
            rounds -= 1
            nxt: set[int] = set()
            for a in sorted(down):
                if pending[a]:  # a's latest time caps the events it must not come before by much
                    ys, w = self._d_stack(a)
                    sel = pending[ys]
                    if sel.any():
                        ys, w = (ys, w) if sel.all() else (ys[sel], w[sel])
                        cap = lt[a] + w
                        hit = (cap < lt[ys] - TIME_EPS).any(axis=1)
                        if hit.any():
                            lt[ys[hit]] = np.minimum(lt[ys[hit]], cap[hit])
                            nxt.update(ys[hit].tolist())
            down = nxt
            nxt = set()
            # an event's earliest time is pushed by every event it waits on: taken over its whole
            # claim stack at once, for the events waiting on one whose earliest time changed
            for z in sorted({z for a in up for z in into[a] if pending[z]}):
                ys, w = self._d_stack(z)
                floor = (e[ys] - w).max(axis=0)
                if (floor > e[z] + TIME_EPS).any():
                    np.maximum(e[z], floor, out=e[z])
                    nxt.add(z)
            up = nxt
        if not every:
            self._d_e[:, cols] = e
            self._d_lt[:, cols] = lt

    def _d_into(self) -> list[set[int]]:
        """Per event y, the events z with a claim edge z -> y (whose earliest time y can push)."""
        if self._d_in is None:
            into: list[set[int]] = [set() for _ in range(self.table.n)]
            for z in range(self.table.n):
                for y in self._claim_stack(z)[0].tolist():
                    into[y].add(z)
            self._d_in = into
        return self._d_in

    def _waits_for_robot(self, x: int, members: Sequence[int]) -> bool:
        """An activity's end waits for its robot to be done, unless the activity is instantaneous here."""
        t = self.table
        return bool(t.is_end[x]) and not self.ready[x] and int(t.start_ev[t.act_of_event[x]]) not in members

    def _performer(self, x: int, k: int) -> int:
        act = int(self.table.act_of_event[x])
        return self.me if act < 0 else int(self.table.perf_k[act, k])

    def _batch(self, choice: Option, busy: set[int]) -> tuple[list[int], list[int]]:
        """The chosen group, extended by what can ride along at the same instant at no cost:
        free events (milestones) and my instantaneous activities that it enables, as long as
        some candidate allows them all. Each claim costs a settle interval; this saves one per
        event a chain of zero-length steps would otherwise need.
        """
        t = self.table
        events = list(choice.events)
        performers = [t.rank[p] for p in choice.performers]
        grew = True
        while grew:
            grew = False
            # not only the frontier: an event the batch itself enables (a milestone right
            # after the end being claimed) rides along too, or it would need a claim of its own
            for x in np.flatnonzero(~self.executed).tolist():
                if x in events or x in busy or not (self.executed[t.s_pred[x]] | np.isin(t.s_pred[x], events)).all():
                    continue
                act = int(t.act_of_event[x])
                if act >= 0 and not (t.is_start[x] and int(t.end_ev[act]) in t.partners[x]):
                    continue  # only free events and instantaneous activities ride along
                unit = [x] if act < 0 else [x, int(t.end_ev[act])]
                trial = events + [y for y in unit if y not in events]
                perf = performers + [self.me] * (len(trial) - len(events))
                if self.grantable(trial, perf, choice.time).any():
                    events, performers = trial, perf
                    grew = True
        return events, performers

    def _urgent(self, o: Option) -> bool:
        """Whether every candidate that allows ``o`` needs it claimed now: a claim sent later
        (one settle interval after this one is settled) would come after its D-aware deadline."""
        t = self.table
        _, d_hi, doomed = self.d_bounds()
        m = self.alive & ~doomed
        hi = np.full(t.K, np.inf)
        for x, p in zip(o.events, o.performers, strict=True):
            m &= self.performer_ok(x, t.rank[p])
            np.minimum(hi, d_hi[x], out=hi)
        return bool(m.any()) and float(hi[m].max()) < o.time + self.settle - TIME_EPS

    def _starts_mine(self, events: Sequence[int], performers: Sequence[str]) -> bool:
        return any(self.table.is_start[x] and p == self.agent for x, p in zip(events, performers, strict=True))

    def _decide(self, now: float, out: Output) -> None:
        """Claim what the policy picks among the groups claimable now: disjoint groups, and at
        most one that starts an activity of mine (my robot does one thing at a time)."""
        t = self.table
        opts = self.options(now)
        busy = {x for c in self.my_claims for x in (t.index[e] for e in c.events)}
        starting = any(self._starts_mine([t.index[e] for e in c.events], c.performers) for c in self.my_claims)
        ready_now = [o for o in opts if o.time <= now + self.settle + TIME_EPS and not busy & set(o.events)]
        later = [o.time - self.settle for o in opts if o.time > now + self.settle + TIME_EPS]
        if later:
            out.wake_at = min(later)
        while ready_now:
            allowed = [o for o in ready_now if not (starting and self._starts_mine(o.events, o.performers))]
            # a group that cannot wait for one more claim round goes first: peers see the same
            # windows, so all of them turn to it, and whoever loses it still has the others
            urgent = [o for o in allowed if self._urgent(o)]
            choice = self.policy(urgent or allowed)
            if choice is None:
                return
            events, performers = self._batch(choice, busy)
            self.seq += 1
            claim = Claim(
                self.agent,
                t.plan_hash,
                self.seq,
                choice.time,
                tuple(t.events[x] for x in events),
                tuple(t.agents[p] for p in performers),
                choice.score,
            )
            busy |= set(events)
            self.my_claims.append(claim)
            self.stats.claims_sent += 1
            self._add_pending(claim)
            out.messages.append(claim)
            starting = starting or self._starts_mine(choice.events, choice.performers)
            ready_now = [o for o in allowed if not busy & set(o.events)]

    def _finish(self, out: Output, now: float) -> Output:
        if self.failure is not None or self.done:
            out.wake_at = None
            return out
        times = [p[0][0] for p in self.pending]
        times.append(self.next_heartbeat)
        times += [
            self.last_heard.get(p, now) + self.loss_timeout + TIME_EPS
            for p in self.table.agents
            if p != self.agent and p not in self.lost and p not in self.loss_claimed
        ]
        times += [] if out.wake_at is None else [out.wake_at]
        deadline = self._next_deadline()
        if deadline is not None:
            times.append(deadline + 2 * TIME_EPS)
        future = [x for x in times if x > now]
        out.wake_at = min(future) if future else None
        return out

    def _next_deadline(self) -> float | None:
        best = math.inf
        for x in self.frontier():
            m = self.alive & self.enabled(x, self.table.partners[x])
            if m.any():
                _, ub = self.window(x)
                best = min(best, float(ub[m].max()))
        return None if math.isinf(best) else best
