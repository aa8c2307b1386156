"""Execution state: what has been executed, the bounds it propagated, the candidates still alive.

The paper's PRUNE-AND-UPDATE-ENABLED over the candidate table: executing an event prunes the
candidates that do not allow it and propagates its time one step (S in one vector, the records
one slot per (event, trie node)); a candidate's window of an event is folded from those slots on
demand (``window``); an event is enabled in the candidates where everything it waits for has
been executed (``enabled``); ``batch_mask`` says which candidates allow a set of events at one
instant. The state right after the epoch is the plan's alone: it is computed in ``start``
(``_prepare_epoch``) and taken at the epoch instead of propagated; the windows before it are
computed there too (``_prepare_now``); ``skip_prepared_epoch`` has the epoch propagated instead
(what a measure of that propagation times). Every change of what is executed, of the candidates
alive or of the table bumps ``version``, on which the frontier's deadlines are kept
(``_deadlines``) and the other parts key what they derive from the state. The first part of a
dispatcher, reading no other: it holds the table (which it moves onto the live candidates, a
bounded slice of the move per call, ``_maybe_reroot``), the configuration, the failure, the log and the
counters, and tells the parts that keep state per candidate of every move and every other change
of the candidates alive through its listener lists (``on_move``, ``on_alive``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt

from .common import TIME_EPS, BoolArray, DispatchConfig, DispatchStats, FloatArray, IntArray
from .slices import ALONE, Steps, drain
from .table import CandidateTable

__all__ = ["ENABLED_COMPILED_FROM", "ExecutionState", "MOVE_SLICE"]

#: the work of a move onto the live candidates one call may do, in array entries gone through (a
#: few milliseconds): a count, not a clock, so where a move is made depends on the calls alone
MOVE_SLICE = 600_000
#: what a slice counts at the least, for the interpreter's own work around its arrays
SLICE_FLOOR = 25_000
#: what a slice of the move counts at the least in the work that bounds a call (``spend``): its
#: Python steps (a cut of each slot store) take some 0.3 ms however few entries they cut
MOVE_STEP_WORK = 300_000
#: from this many trie nodes blocking an event, ``enabled`` takes its mask from the compiled pass
#: (``CandidateTable.free_of``), below from the numpy passes: the same mask either way. Measured on
#: every call of simulated runs (fig. 2, three agents, n = 10-16, six balls, two arms), both ways:
#: with no node blocking, the numpy passes (a row of ones and a test per wait) take some 8 us
#: against the compiled call's 15 (20 against 50 at K = 31,464), whatever the width; with one or
#: two nodes the two are about alike, with more the compiled pass is faster (the numpy passes count
#: the ranges twice over, and up to twice as slow on the two-arm plan); the total is least here
ENABLED_COMPILED_FROM = 1


class ExecutionState:
    """Executed events, bounds and live candidates of one agent's copy of the plan (the other parts
    read it; it reads none of them)."""

    def __init__(self, table: CandidateTable, config: DispatchConfig) -> None:
        #: the table of the candidates this state is over; re-rooting moves it (``_maybe_reroot``)
        self.table = t = table
        self.config = config
        self.me = t.rank[config.agent]
        self._owed: list[BoolArray] = []  # moves due, not made yet: the live candidates of each (``_maybe_reroot``)
        #: the first owed move's table being cut, a slice per call (``CandidateTable.restrict_steps``)
        self._moving: Generator[int, None, tuple[CandidateTable, IntArray, IntArray]] | None = None
        #: the table's state after the epoch and this dispatcher's copies of its bounds (``_prepare_epoch``)
        self._own_after_epoch: tuple[tuple[Any, ...], FloatArray, FloatArray, FloatArray, FloatArray] | None = None
        self._skip_prepared = False  # the epoch propagated, not taken as prepared (``skip_prepared_epoch``)
        n, k = t.n, t.K
        self.lb_s = np.full(n, -np.inf)
        self.ub_s = np.full(n, np.inf)
        self.lb_flat = np.full(t.n_lb, -np.inf)  # per (event, trie node) slot
        self.ub_flat = np.full(t.n_ub, np.inf)
        self.alive = np.ones(k, dtype=bool)
        self.time = np.full(n, np.nan)
        self.by = np.full(n, -1, dtype=np.int64)
        self.executed = np.zeros(n, dtype=bool)
        self.failure: str | None = None
        self.log: list[str] = []
        self.stats = DispatchStats()
        #: bumped by every change of what has been executed, of the candidates alive or of the
        #: table: the parts key what they derive from the state on it (``RobotPromises._memo``)
        self.version = 0
        #: the work done so far, in array entries gone through (``spend``): what bounds a call (``slices``)
        self.work = 0
        # until an event it reads is executed (``CandidateTable.readers``)
        self._enabled_cache: dict[tuple[int, tuple[int, ...]], BoolArray] = {}
        self._window_cache: dict[int, tuple[FloatArray, FloatArray]] = {}
        self._reads: dict[tuple[int, int], list[tuple[IntArray, npt.NDArray[np.int32]]]] = {}  # ``_reads_at``
        self._deadline_cache: tuple[int, tuple[float, list[tuple[int, IntArray, FloatArray]]]] | None = None
        # per event, its record slots folded along the trie (lower, upper): until an execution writes them
        self._folds: tuple[dict[int, FloatArray], dict[int, FloatArray]] = ({}, {})
        #: per event with a fold kept, the record slots executions wrote since (lower, upper): the
        #: fold is folded again below those alone when next read (``_folded``)
        self._written: tuple[dict[int, list[tuple[IntArray, IntArray]]], dict[int, list[tuple[IntArray, IntArray]]]] = ({}, {})
        #: the parts that keep state per candidate, told of every move onto a smaller table (the
        #: table and the columns of the candidates kept), of every move falling due (the columns
        #: it will keep, ``_maybe_reroot``) and of every other change of ``alive``
        self.on_move: list[Callable[[CandidateTable, IntArray], None]] = []
        self.on_owe: list[Callable[[IntArray], None]] = []
        self.on_alive: list[Callable[[], None]] = []

    def spend(self, rows: int = 0, cols: int | None = None) -> None:
        """Count a piece of work over the candidates: ``rows`` event rows (the table's events if 0) of
        ``cols`` columns (the table's candidates if None), at least ``SLICE_FLOOR``."""
        t = self.table
        self.work += max((rows or t.n) * (t.K if cols is None else cols), SLICE_FLOOR)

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

    def window(self, x: int) -> tuple[FloatArray, FloatArray]:
        """Per-candidate [lb, ub] of event ``x`` (dead candidates included)."""
        hit = self._window_cache.get(x)
        if hit is not None:
            return hit
        t = self.table
        lo, hi = self._folded(x)
        lb = np.maximum(self.lb_s[x], lo[t.lb_of[x].cand])
        ub = np.minimum(self.ub_s[x], hi[t.ub_of[x].cand])
        self._window_cache[x] = (lb, ub)
        return lb, ub

    def window_at(self, x: int, cols: IntArray) -> tuple[FloatArray, FloatArray]:
        """``window(x)`` of the candidates ``cols`` alone (the same values), read from the folded
        slots without gathering every candidate's; not cached."""
        hit = self._window_cache.get(x)
        if hit is not None:
            return hit[0][cols], hit[1][cols]
        lo, hi = self._folded(x)
        lb = np.maximum(self.lb_s[x], lo[self._reads_at(x, 0, cols)])
        ub = np.minimum(self.ub_s[x], hi[self._reads_at(x, 1, cols)])
        return lb, ub

    def _reads_at(self, x: int, side: int, cols: IntArray) -> npt.NDArray[np.int32]:
        """Which folded slot of event ``x`` (``side`` 0: lower, 1: upper bounds) each of the candidates
        ``cols`` reads, kept for the last two ``cols`` asked for (the same arrays: the D-aware
        windows pass the columns they work on until those change, the deadlines theirs per
        ``version``): a gather fewer per read."""
        kept = self._reads.get((x, side), [])
        for seen, at in kept:
            if seen is cols:
                return at
        of = self.table.lb_of[x] if side == 0 else self.table.ub_of[x]
        at = of.cand[cols]
        self._reads[(x, side)] = [(cols, at), *kept[:1]]
        return at

    def upper_at(self, x: int, cols: IntArray) -> FloatArray:
        """The upper half of ``window_at(x, cols)``."""
        hit = self._window_cache.get(x)
        if hit is not None:
            out: FloatArray = hit[1][cols]
            return out
        hi = self._folded(x)[1]
        ub: FloatArray = np.minimum(self.ub_s[x], hi[self._reads_at(x, 1, cols)])
        return ub

    def _upper_of(self, x: int, cols: IntArray) -> FloatArray:
        """``upper_at(x, cols)`` for columns asked for once (no read kept for them, ``_reads_at``)."""
        hit = self._window_cache.get(x)
        if hit is not None:
            out: FloatArray = hit[1][cols]
            return out
        ub: FloatArray = np.minimum(self.ub_s[x], self._folded(x)[1][self.table.ub_of[x].cand[cols]])
        return ub

    def _folded(self, x: int) -> tuple[FloatArray, FloatArray]:
        """Event ``x``'s record slots folded along the trie (``slots.SlotBounds.fold``, in the slots' order): lower,
        upper. A fold the executions since have written slots of (``_written``) is folded again from
        it, below those slots only (``SlotBounds.refold``): the same values as folding it anew."""
        t = self.table
        lo, hi = self._folds
        for side, folds, of, flat in ((0, lo, t.lb_of, self.lb_flat), (1, hi, t.ub_of, self.ub_flat)):
            written = self._written[side].pop(x, None)
            if x not in folds or written is not None:
                folds[x] = of[x].refold(flat, side == 0, folds.get(x) if written is not None else None, written or ())
        return lo[x], hi[x]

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
            act = int(t.act_of_event[x])
            # where the agent's previous activity b has not ended, a start waits: a test per such b,
            # not a gather of every candidate's previous end
            waits = [b for b in t.prev_kinds(act) if not done[t.end_ev[b]]] if t.is_start[x] else []
            en = t.free_of(x, blocked, act, waits, compiled=blocked.size >= ENABLED_COMPILED_FROM)
            if t.is_end[x]:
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
        self.spend(4 * len(events))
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

    def _apply(self, events: Sequence[int], performers: Sequence[int], time: float, mask: BoolArray) -> None:
        """Execute ``events`` at ``time`` (each by its performer), ``mask`` the candidates that allow it:
        the paper's PRUNE-AND-UPDATE-ENABLED. Prune to ``mask``, fix each event at its time and
        propagate it one step (S and the record edges incident to it); the enabled events and their
        windows are read on demand from the bounds (``window``, ``enabled``)."""
        t = self.table
        self.spend()
        self.alive = mask
        pairs = list(zip(events, performers, strict=True))
        if pairs and self._adopt_epoch(pairs[0][0], pairs[0][1], time):
            pairs = pairs[1:]  # the epoch, first of its claim: applied from the bounds prepared for it
        stale = {z for x, _ in pairs for z in t.readers[x]}
        for key in [k for k in self._enabled_cache if k[0] in stale]:
            del self._enabled_cache[key]
        for x, p in pairs:
            self.executed[x] = True
            self.time[x] = time
            self.by[x] = p
            self._propagate(x, time)
            for y in t.touches[x]:  # only the windows x's edges bound have changed
                self._window_cache.pop(y, None)
            # and of those, the record slots of fewer: a fold is kept with the ranges of its slots x
            # wrote, to be folded again there alone (``_folded``), where the table has them
            for side, touched in ((0, t.lb_touch[x]), (1, t.ub_touch[x])):
                folds, written, below = self._folds[side], self._written[side], t.written_below(side, x)
                for y in touched:
                    if y not in folds:
                        continue
                    if below is None or y not in below:
                        del folds[y]
                        written.pop(y, None)
                    else:
                        written.setdefault(y, []).append(below[y])
        self.version += 1
        self._maybe_reroot(defer=True)  # made by a call with less to do (``Dispatcher.tick``)

    def _prepare_epoch(self) -> None:
        """Before the epoch (``start``): the bounds right after it, with every window and the enabled
        events then, into the table's cache (``CandidateTable.after_epoch``, shared by the dispatchers
        of one process). The epoch is executed first, at 0, and nothing executed before it bounds
        anything, so that state is the plan's alone; ``_apply`` takes it instead of propagating."""
        t = self.table
        if self.executed.any() or not t.K:
            return
        t.prepare_refolds()  # where each execution's writes fall in the folds: found now, not during the run
        if t.after_epoch is None:
            self._compute_after_epoch()
        pre = t.after_epoch
        assert pre is not None
        # this dispatcher's own copies of the bounds, made now: the epoch then takes them as they are
        self._own_after_epoch = (pre, pre[0].copy(), pre[1].copy(), pre[2].copy(), pre[3].copy())

    def _prepare_now(self) -> None:
        """Before the epoch (``Dispatcher.prepare``): every window and the frontier's enabled candidates
        while nothing is executed, into this state's caches, so the first calls read them (they need
        no time: nothing executed, nothing propagated)."""
        if self.executed.any():
            return
        for x in range(self.table.n):
            self.window(x)
        for x in self.frontier():
            self.enabled(x, self.table.partners[x])

    def skip_prepared_epoch(self) -> None:
        """Have the epoch propagated when it is executed, as the paper's dispatcher does, instead of
        taken from the state prepared for right after it (``_prepare_epoch``): for this state alone,
        the table's prepared state (``CandidateTable.after_epoch``) left as it is for the others.
        The same state either way, bit for bit (tested); what a measure of the epoch's propagation
        times (``chaski_core.bench.first_event_latency``). Before the epoch only: after it, nothing
        is left to skip."""
        self._own_after_epoch = None
        self._skip_prepared = True

    def _compute_after_epoch(self) -> None:
        """``CandidateTable.after_epoch``: the epoch propagated over a scratch state, every window read."""
        t = self.table
        scratch = ExecutionState(t, replace(self.config, reroot=0.0))
        scratch._apply([t.epoch], [self.me], 0.0, scratch.alive.copy())
        for x in range(t.n):
            scratch.window(x)
        for x in scratch.frontier():
            scratch.enabled(x, t.partners[x])
        t.after_epoch = (
            scratch.lb_s,
            scratch.ub_s,
            scratch.lb_flat,
            scratch.ub_flat,
            scratch._window_cache,
            scratch._folds,
            scratch._enabled_cache,
        )

    def _adopt_epoch(self, x: int, p: int, time: float) -> bool:
        """Execute the epoch ``x`` at ``time`` by ``p`` from the state prepared before it (``_prepare_epoch``),
        if that is what this is: the epoch at exactly 0 with nothing executed yet (the same values
        as propagating it here: the same operations were made on the same bounds)."""
        t = self.table
        pre = t.after_epoch
        if (
            pre is None
            or self._skip_prepared
            or x != t.epoch
            or time != 0.0
            or math.copysign(1.0, time) < 0
            or self.executed.any()
        ):
            return False
        lb_s, ub_s, lb_flat, ub_flat, windows, folds, enabled = pre
        own = self._own_after_epoch
        if own is not None and own[0] is pre:  # copied in ``start``: taken as they are
            self.lb_s, self.ub_s, self.lb_flat, self.ub_flat = own[1], own[2], own[3], own[4]
        else:
            np.copyto(self.lb_s, lb_s)
            np.copyto(self.ub_s, ub_s)
            np.copyto(self.lb_flat, lb_flat)
            np.copyto(self.ub_flat, ub_flat)
        self._own_after_epoch = None
        self._window_cache = dict(windows)  # the arrays are shared, never written in place
        self._folds = (dict(folds[0]), dict(folds[1]))
        self._written = ({}, {})
        self._enabled_cache = dict(enabled)
        self.executed[x] = True
        self.time[x] = time
        self.by[x] = p
        return True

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
        """Drop candidates in which an enabled event's deadline is already behind ``time``.

        The epoch is due at 0 in every candidate (a trace puts it there), though its window in
        the network is unbounded: its claim settles by 0 only if made by -D, so an epoch still
        unexecuted after 0 can never be, and the run fails saying so instead of waiting forever.
        """
        ep = self.table.epoch
        if not self.executed[ep] and time > TIME_EPS:
            self._set_alive(
                np.zeros(self.table.K, dtype=bool),
                f"the epoch {self.table.events[ep]} was not claimed in time: it executes at 0, so its claim"
                f" had to be made by -{self.config.settle:g} (the settle interval), and now is {time:.9g}",
            )
            return
        soonest, rows = self._deadlines()
        if not soonest < time - TIME_EPS:
            return  # no live candidate's deadline is behind ``time``: nothing to drop
        dead = np.zeros(self.table.K, dtype=bool)
        late: list[tuple[float, int]] = []
        for x, idx, ub in rows:
            over = ub < time - TIME_EPS
            if over.any():
                dead[idx[over]] = True
                late.append((float(ub[over].max()), x))
        if late:
            latest, x = max(late)
            reason = (
                f"{self.table.events[x]} can no longer be executed in time: its latest deadline {latest:.9g} is before {time:.9g}"
            )
            self._set_alive(self.alive & ~dead, reason)

    def _deadlines(self) -> tuple[float, list[tuple[int, IntArray, FloatArray]]]:
        """Per frontier event enabled in some live candidate: those candidates (ascending) and their
        deadlines there, with the soonest of them all (kept per ``version``: no time in it). Where
        few candidates are alive (a move onto them owed), only the windows of those where the event
        is enabled are read: the same values, without gathering every candidate's."""
        hit = self._deadline_cache
        if hit is not None and hit[0] == self.version:
            return hit[1]
        t = self.table
        self.spend()
        cols = np.flatnonzero(self.alive) if 2 * int(self.alive.sum()) < t.K else None
        rows: list[tuple[int, IntArray, FloatArray]] = []
        soonest = np.inf
        for x in self.frontier():
            en = self.enabled(x, t.partners[x])
            if cols is None:
                idx = np.flatnonzero(en & self.alive)
                ub = self.window(x)[1][idx]
            else:
                idx = cols[en[cols]]
                ub = self._upper_of(x, idx)
            if idx.size:
                rows.append((x, idx, ub))
                soonest = min(soonest, float(ub.min()))
        out = (soonest, rows)
        self._deadline_cache = (self.version, out)
        return out

    def _fail(self, reason: str) -> None:
        self.failure = reason
        self.log.append(f"FAILED: {reason}")

    def _set_alive(self, alive: BoolArray, reason: str) -> None:
        """Drop candidates (an overdue deadline, a lost agent) and tell the parts (``on_alive``)."""
        if not alive.any() and self.failure is None:
            self.failure = reason
            self.log.append(f"FAILED: {reason}")
        self.alive = alive
        self.version += 1
        for changed in self.on_alive:
            changed()

    def _maybe_reroot(self, defer: bool = False, step: bool = False) -> None:
        """Move onto the table of the live candidates once few are left (``CandidateTable.restrict``).

        Every read gathers over the table's candidates, dead or alive: after a few executions on
        a large plan most of that work is for candidates long dropped. The move keeps every live
        candidate's bounds, so what this dispatcher decides does not change, only what it costs.
        A move falls due where it always did; with ``defer`` it is owed and made by a later call
        with less to do, onto the candidates alive when it fell due: the same tables, in the same
        order (``on_owe`` tells the parts which columns the move will keep). With ``step`` only a
        slice of the owed work is done, slices of ``CandidateTable.restrict_steps`` up to
        ``MOVE_SLICE`` array entries (a few milliseconds; the last slice makes the move), so no
        single call pays for a whole move; without, every owed move is made now. The parts that keep state per candidate cut it to the same columns
        (``on_move``).
        """
        drain(self._reroot_steps(defer, step))

    def _reroot_steps(self, defer: bool = False, step: bool = False) -> Steps[None]:
        """``_maybe_reroot`` in steps (``slices``): a step per slice of the table's cut. Which slices
        a call of it makes is counted in ``MOVE_SLICE`` as ever; the steps only spread them over calls."""
        size = int(self._owed[-1].sum()) if self._owed else self.table.K
        live = int(self.alive.sum())
        if 0 < live <= self.config.reroot * size and live != size:
            self._owed.append(self.alive.copy())
            cols = np.flatnonzero(self.alive)
            for owed in self.on_owe:
                owed(cols)
        spent = 0
        while self._owed and not defer:
            if self._moving is None:
                self._moving = self.table.restrict_steps(self._owed[0])
            try:
                entries = next(self._moving)
                spent += max(entries, SLICE_FLOOR)  # a slice costs its Python steps too
                self.work += max(entries, MOVE_STEP_WORK)
            except StopIteration as made:
                self._moving = None
                yield from self._move_steps(*made.value)
                spent += 3 * self.table.K * self.table.n
            if step and spent >= MOVE_SLICE:
                break
            yield None

    def _move(self, sub: CandidateTable, ub_from: IntArray, lb_from: IntArray) -> None:
        """Make the first owed move: onto ``sub``, whose bound slots were ``ub_from``, ``lb_from`` here."""
        drain(self._move_steps(sub, ub_from, lb_from))

    def _move_steps(self, sub: CandidateTable, ub_from: IntArray, lb_from: IntArray) -> Steps[None]:
        """``_move`` in steps (``slices``): each part cuts its columns in a call of its own (the state
        is between tables meanwhile, and nothing but this work runs)."""
        keep = self._owed.pop(0)
        cols = np.flatnonzero(keep)
        cost = self.table.K * self.table.n  # a part's cut of its [event, candidate] arrays, of this table
        self.ub_flat = self.ub_flat[ub_from]
        self.lb_flat = self.lb_flat[lb_from]
        for moved in self.on_move:
            yield ALONE
            moved(sub, cols)
            self.work += cost
        self.work += cost
        self._enabled_cache.clear()
        self._window_cache.clear()
        self._reads.clear()
        self._folds = ({}, {})
        self._written = ({}, {})
        self.alive = self.alive[cols]
        self._owed = [m[cols] for m in self._owed]
        self.table = sub
        self.version += 1
        self.stats.reroots += 1

    def _next_deadline(self) -> float | None:
        best = 0.0 if not self.executed[self.table.epoch] else math.inf  # the epoch is due at 0 (``_kill_overdue``)
        for _, _, ub in self._deadlines()[1]:  # each one's latest deadline over its candidates
            best = min(best, float(ub.max()))
        return None if math.isinf(best) else best
