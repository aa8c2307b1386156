"""The candidate table: a compiled plan laid out for dispatch (S, the record trie, one leaf per candidate).

Owns the layout only, never an execution: the trie in preorder (a subtree is a range of
candidates), each event's record slots laid out (``slots``: ``SlotBounds`` per event, the edges
grouped by event in ``EventEdges``; a slot's subtree is a range of its event's slots, so a fold is
folded again below written slots alone, ``written_below``), per-candidate facts (performers,
orders, groups), the masks of trie ranges (``expand``, ``free_of``; compiled as
``kernels.free_ranges``, the numpy pass here its reference), the cut to the live candidates
(``restrict``, or in slices of bounded work, ``restrict_steps``), and caches every dispatcher of
the process shares (among them the execution state right after the epoch, ``after_epoch``, and
the claim stacks, ``claim_cache``, held as the rows of the claim graph's arrays:
``paths.ClaimStacks``).
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Generator, Mapping, Sequence
from typing import Any

import numpy as np

from ..baseline import ComponentSTNSet
from ..compile import CompiledPlan, EdgeList, plan_hash
from ..plan import Plan
from . import kernels
from .common import BoolArray, FloatArray, IntArray
from .paths import ClaimStacks, DistCache
from .slots import CutSlotBounds, EventEdges, SlotBounds

__all__ = ["CandidateTable"]


_NO_INTS = np.zeros(0, dtype=np.int64)
_NO_BOOLS = np.zeros(1, dtype=bool)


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
        self._prev_kinds: dict[int, list[int]] = {}  # ``prev_kinds``
        self._unblocked: dict[tuple[int, bytes], BoolArray] = {}  # ``unblocked``
        #: per (side, event), ``written_below`` (``prepare_refolds``)
        self._refolds: dict[tuple[int, int], dict[int, tuple[IntArray, IntArray]] | None] = {}
        self._reach: dict[int, list[tuple[int, FloatArray]]] = {}
        #: the dispatchers' D-aware bounds right after the epoch, per settle interval D
        self.d_cache: dict[float, tuple[FloatArray, FloatArray]] = {}
        #: the claim stacks per (D, event), every event's under a D laid out as the claim graph's
        #: arrays once all are held (``ClaimStacks``)
        self.claim_cache = ClaimStacks(n)
        #: the promises' distances per (D, event, executed set), shared as the other caches are
        self.dist_cache = DistCache(limit=256)
        #: the execution state right after the epoch (``ExecutionState._prepare_epoch``), once computed
        self.after_epoch: tuple[Any, ...] | None = None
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
        self._node_depth = depth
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
        self.out = EventEdges(n, u, own, v, w, self._ub_slot_e)  # executing u tightens ub of v
        self.inc = EventEdges(n, v, own, u, w, self._lb_slot_e)  # executing v tightens lb of u
        self._index_events()
        self.ub_of: list[SlotBounds] | CutSlotBounds = [self._bounds(ub_key, x) for x in range(n)]
        self.lb_of: list[SlotBounds] | CutSlotBounds = [self._bounds(lb_key, x) for x in range(n)]

    def _index_events(self) -> None:
        """Per event: what it waits for through the records (``pred``) and whose windows it touches."""
        n = self.n
        _, u, v, _ = self._edges
        #: per event x, the (node, event) pairs x waits for through the records
        self.pred: list[tuple[IntArray, IntArray]] = []
        for x in range(n):
            o, z, wt = self.out.row(x)
            self.pred.append((o[wt <= 0], z[wt <= 0]))
        # executing u writes the upper bound slots of v (edge u -> v), and v the lower ones of u
        ub_near = np.zeros((n, n), dtype=bool)
        ub_near[u, v] = True
        #: per event x, the events whose record slots executing x writes: lower, upper bounds
        self.lb_touch = [np.flatnonzero(ub_near[:, x]).tolist() for x in range(n)]
        self.ub_touch = [np.flatnonzero(ub_near[x]).tolist() for x in range(n)]
        # x's S neighbours and the events a record edge joins it to, either way
        near = np.isfinite(self.s) | np.isfinite(self.s).T | ub_near | ub_near.T
        np.fill_diagonal(near, True)
        #: per event x, the events whose windows executing x can change (x, its S and record neighbours)
        self.touches = [np.flatnonzero(near[x]).tolist() for x in range(n)]
        #: per event y, the events whose enablement reads whether y is executed (``ExecutionState.enabled``):
        #: y's S and record successors, the starts after an activity y ends, the end of one y starts
        readers: list[set[int]] = [set() for _ in range(n)]
        for x in range(n):
            reads = set(self.s_pred[x].tolist()) | set(self.pred[x][1].tolist())
            act = int(self.act_of_event[x])
            if self.is_start[x]:
                prev = self.prev[act]
                reads |= set(self.end_ev[np.unique(prev[prev >= 0])].tolist())
            elif self.is_end[x]:
                reads.add(int(self.start_ev[act]))
            for y in reads:
                readers[y].add(x)
        self.readers = [sorted(r) for r in readers]

    def _layout_cut(
        self, sub: CandidateTable, ks: IntArray, old: IntArray, new_id: IntArray, sel: BoolArray
    ) -> Generator[int, None, tuple[IntArray, IntArray]]:
        """Lay ``sub`` out as the cut of this table to the candidates ``ks`` (trie nodes ``old`` kept,
        renumbered by ``new_id``; edges ``sel`` kept): what ``_layout`` would compute, taken from here
        by renumbering instead of walks up the trie. Returns, per upper and per lower bound slot of
        ``sub``, the slot it was here. A generator: it pauses between slices of the work, each time
        with the count of array entries the slice went through (``restrict_steps``)."""
        n, N = self.n, len(old)
        own, u, v, w = self._edges
        edges = np.flatnonzero(sel)
        own_s, u_s, v_s, w_s = new_id[own[edges]], u[edges], v[edges], w[edges]
        yield sel.size + 5 * edges.size
        sub.N = N
        sub._edges = (own_s, u_s, v_s, w_s)
        up = self.parent[old]
        sub.parent = np.append(np.where(up == self.N, N, new_id[up]), N).astype(np.int64)
        sub._node_depth = np.append(self._node_depth[old], 0)
        sub.cand_node = new_id[self.cand_node[ks]]
        K = sub.K
        leaf_depth = sub._node_depth[sub.cand_node]
        sub.depth = int(leaf_depth.max()) if K else 0
        # a node's candidates there are its candidates here that are kept: still a range
        sub.lo = np.append(np.searchsorted(ks, self.lo[old]), K).astype(np.int64)
        sub.hi = np.append(np.searchsorted(ks, self.hi[old]), 0).astype(np.int64)
        yield 4 * N + 2 * K
        shallow = np.flatnonzero(leaf_depth < sub.depth)  # the walk of ``_layout`` takes these past the root
        if shallow.size:
            sub.lo[N], sub.hi[N] = shallow[0], shallow[-1] + 1
        froms = []
        for slot_e, count in ((self._ub_slot_e, self.n_ub), (self._lb_slot_e, self.n_lb)):
            kept = np.zeros(count, dtype=bool)
            kept[slot_e[edges]] = True
            prefix = np.concatenate([[0], np.cumsum(kept)]).astype(np.int64)
            froms.append((kept, prefix, prefix[slot_e[edges]]))
            yield 3 * count + 2 * edges.size
        (ub_kept, ub_prefix, ub_slot), (lb_kept, lb_prefix, lb_slot) = froms
        sub.n_ub, sub.n_lb = int(ub_prefix[-1]), int(lb_prefix[-1])
        sub._ub_slot_e, sub._lb_slot_e = ub_slot, lb_slot
        # a stable sort of a subsequence is the subsequence of the stable sort
        renum = np.cumsum(sel) - 1
        yield 3 * sel.size
        picked = self.out.order[np.flatnonzero(sel[self.out.order])]  # faster than a boolean mask
        yield 3 * sel.size
        sub.out = yield from EventEdges.built(n, u_s, own_s, v_s, w_s, ub_slot, renum[picked])
        picked = self.inc.order[np.flatnonzero(sel[self.inc.order])]
        yield 3 * sel.size + 2 * edges.size
        sub.inc = yield from EventEdges.built(n, v_s, own_s, u_s, w_s, lb_slot, renum[picked])
        yield 2 * edges.size
        sub._index_events()
        yield 400 * n * n + edges.size  # its loops over events and their neighbours are the interpreter's
        sub.ub_of = CutSlotBounds(self.ub_of, ub_kept, ub_prefix, ks)
        sub.lb_of = CutSlotBounds(self.lb_of, lb_kept, lb_prefix, ks)
        return np.flatnonzero(ub_kept), np.flatnonzero(lb_kept)

    def restrict(self, keep: BoolArray) -> tuple[CandidateTable, IntArray, IntArray]:
        """The table of the candidates in ``keep`` alone, and where each of its bound slots was here.

        The trie is cut to the paths of those candidates; everything per candidate is sliced,
        nothing is recompiled. ``partners`` stay those of this table, so a dispatcher moved onto
        the restriction decides exactly as it would have here (``Dispatcher`` re-roots once few
        candidates are left: reads then cost what the live candidates cost). Returns the table and,
        per upper and per lower bound slot of it, the slot it was here. The last few are cached,
        so dispatchers of one process that prune alike share them.
        """
        steps = self.restrict_steps(keep)
        while True:
            try:
                next(steps)
            except StopIteration as done:
                result: tuple[CandidateTable, IntArray, IntArray] = done.value
                return result

    def restrict_steps(self, keep: BoolArray) -> Generator[int, None, tuple[CandidateTable, IntArray, IntArray]]:
        """``restrict`` in slices: a generator that pauses between slices of the work, yielding after
        each the count of array entries it went through (a deterministic measure of its cost), and
        returns what ``restrict`` returns (so a dispatcher can spread a move over calls,
        ``ExecutionState._maybe_reroot``). Nothing of this table changes before it returns; the
        result is the one ``restrict`` gives, and is cached as it is."""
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
        sel = on[self._edges[0]]
        yield (self.depth + 3) * ks.size + 2 * self.N + sel.size
        sub = copy.copy(self)
        sub.K = len(ks)
        sub.cand_assign = self.cand_assign[ks]
        sub.orders = [self.orders[k] for k in ks.tolist()]
        sub.perf_k = self.perf_k[:, ks].copy()
        sub.prev = self.prev[:, ks].copy()
        sub.group = self.group[:, ks].copy()
        sub.gsize = self.gsize[:, ks].copy()
        yield 4 * self.n * ks.size
        ub_from, lb_from = yield from self._layout_cut(sub, ks, old, new_id, sel)
        # what was derived per candidate here holds there, column by column: ``cached`` cuts it
        # on first use (an event that only dropped candidates reached stays listed, with no
        # edge: infinite weights, empty masks)
        sub._waits, sub._reach, sub.d_cache, sub._subs = {}, {}, {}, {}
        sub.claim_cache = ClaimStacks(self.n)
        sub._prev_kinds, sub._unblocked = {}, {}
        sub._refolds = {}  # its slots are numbered anew: its folds are folded anew
        sub._origin = (self, ks)
        sub.dist_cache = self.dist_cache.cut(ks)
        sub.after_epoch = None  # that of this table's candidates: not cut, made anew if asked for
        # the claim stacks held here, cut now, a few per slice, as ``cached`` would cut them on
        # first use: the first propagation after the move would otherwise pay for all of them
        # (row-major: their rows are read one at a time); a D laid out here is laid out there alike,
        # each stack cut into its rows of one array, the neighbours the very arrays held here (the
        # stacks and the layouts are read at one instant: every stack of a D laid out is its rows)
        layouts = dict(self.claim_cache.layouts)
        cuts = {d: np.empty((w.shape[0], ks.size)) for d, (_, w, _) in layouts.items()}
        for (d, z), (ys, w) in list(self.claim_cache.items()):
            yield w.shape[0] * ks.size  # the next stack's cut
            lay = layouts.get(d)
            if lay is None:
                sub.claim_cache[(d, z)] = (ys, np.take(w, ks, axis=1))
            else:
                np.take(w, ks, axis=1, out=cuts[d][int(lay[2][z]) : int(lay[2][z + 1])])
        for d, (ys_all, _, start) in layouts.items():
            sub.claim_cache.adopt(d, (ys_all, cuts[d], start))
        # and every event's bounds cut (``CutSlotBounds``), as the first reads after the move would
        for x in range(self.n):
            yield 2 * ks.size + self.ub_of[x].b - self.ub_of[x].a + self.lb_of[x].b - self.lb_of[x].a
            _ = sub.ub_of[x], sub.lb_of[x]  # cut now (cached in the table)
        yield 3 * self.n * ks.size + ub_from.size + lb_from.size  # what the move itself then does
        hit = self._subs.get(key)  # built meanwhile by another dispatcher of this process
        if hit is None:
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
                hit = (up[0], np.take(up[1], ks, axis=1)) if name == "claim_cache" else [(y, arr[ks]) for y, arr in up]
                cache[key] = hit
        return hit

    def _bounds(self, keys: IntArray, x: int) -> SlotBounds:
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
        return SlotBounds(int(a), int(b), levels, cand.astype(np.int32))

    def expand(self, nodes: IntArray) -> BoolArray:
        """The candidates below any of ``nodes``."""
        ranges = kernels.free_ranges
        if ranges is not None:
            free = np.empty(self.K, dtype=bool)
            ranges(self.lo, self.hi, np.ascontiguousarray(nodes, dtype=np.int64), _NO_INTS, _NO_BOOLS, free)
            out: BoolArray = ~free
            return out
        diff = np.bincount(self.lo[nodes], minlength=self.K + 1) - np.bincount(self.hi[nodes], minlength=self.K + 1)
        out = np.cumsum(diff[:-1]) > 0
        return out

    def written_below(self, side: int, x: int) -> dict[int, tuple[IntArray, IntArray]] | None:
        """Per event y whose record slots executing ``x`` writes (``side`` 0: lower, 1: upper bounds),
        those slots and every slot below them as ranges of y's slots (``SlotBounds.below``), for
        ``ExecutionState._folded`` to fold again alone; prepared for every event before the epoch
        (``prepare_refolds``), None where not (a cut table: its folds are folded anew)."""
        return self._refolds.get((side, x))

    def prepare_refolds(self) -> None:
        """Before the epoch: ``written_below`` of every event, both sides (some 0.1 s on the largest
        plans, paid while the plan loads, not in the call that first executes the event)."""
        cache = self._refolds
        for side, csr, of in ((0, self.inc, self.lb_of), (1, self.out, self.ub_of)):
            for x in range(self.n):
                if (side, x) in cache:
                    continue
                sl, (_, other, _) = csr.slots(x), csr.row(x)
                order = np.argsort(other, kind="stable")  # x's slots grouped by the event they bound
                other, sl = other[order], sl[order]
                cut = np.flatnonzero(other[1:] != other[:-1]) + 1
                per: dict[int, tuple[IntArray, IntArray]] | None = {}
                for i, j in zip(np.append(0, cut).tolist(), np.append(cut, other.size).tolist(), strict=True):
                    if i == j:
                        continue
                    y = int(other[i])
                    ranges = of[y].below(sl[i:j] - of[y].a)
                    if ranges is None or per is None:
                        per = None
                        continue
                    per[y] = ranges
                cache[(side, x)] = per

    def free_of(self, x: int, blocked: IntArray, act: int, waits: Sequence[int], compiled: bool = True) -> BoolArray:
        """The candidates below none of the trie nodes ``blocked`` (``unblocked``) whose activity before
        ``act`` (``prev``) is none of ``waits``, as a fresh array: ``unblocked(x, blocked)`` and a
        ``prev[act] != b`` per b of ``waits``, in one pass where compiled (``kernels.free_ranges``);
        by those numpy passes, the same mask, without numba or where the caller asks (``compiled``
        False: ``ExecutionState.enabled`` on calls too small to pay for the compiled call)."""
        ranges = kernels.free_ranges
        if ranges is None or not compiled:
            en = self.unblocked(x, blocked) if blocked.size else np.ones(self.K, dtype=bool)
            prev = self.prev[act]
            for b in waits:
                en &= prev != b
            return en
        flags = np.zeros(len(self.activities) + 1, dtype=bool)
        flags[np.asarray(waits, dtype=np.int64) + 1] = True
        en = np.empty(self.K, dtype=bool)
        prev = self.prev[act] if len(waits) else _NO_INTS
        ranges(self.lo, self.hi, np.ascontiguousarray(blocked, dtype=np.int64), prev, flags, en)
        return en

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

    def unblocked(self, x: int, blocked: IntArray) -> BoolArray:
        """``~expand(blocked)``, the candidates below none of the trie nodes ``blocked`` (those of
        ``x``'s waits not executed yet): a fresh array, from a cache of the last few such sets
        (shared by the dispatchers of the process, and asked for again by one dispatcher for
        another set of events counted as executed that leaves the same waits)."""
        key = (x, blocked.tobytes())
        hit = self._unblocked.get(key)
        if hit is None:
            hit = ~self.expand(blocked)
            if len(self._unblocked) >= 256:
                self._unblocked.pop(next(iter(self._unblocked)))
            self._unblocked[key] = hit
        return hit.copy()

    def prev_kinds(self, act: int) -> list[int]:
        """The activities that come right before ``act`` (by its agent) in some candidate (cached)."""
        hit = self._prev_kinds.get(act)
        if hit is None:
            prev = self.prev[act]
            hit = self._prev_kinds[act] = np.unique(prev[prev >= 0]).tolist()
        return hit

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
