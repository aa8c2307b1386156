"""Settle-aware windows: what the settle interval D does to every candidate's windows.

Every claim needs D of notice, so an event that waits for an event of another claim comes at
least D after it (``_claim_edges``: the candidate's network with every such precedence tightened
to D). The D-aware bounds (``d_bounds``) are that network's windows, propagated by Bellman-Ford
from what has been executed (the first step from an executed event too: what waits for it comes
D after it, ``_floor_waits``; without it a start after the epoch could look claimable with the
epoch itself, and a candidate that needs that looked completable: paper-k4-h0-p2-s206 on one
drawn candidate died at 62.5 ms instead of being refused at start); computed once for the bounds just after the epoch (``_d_base``,
shared per D through the table) and then updated per execution over the live candidates only.
A candidate whose D-aware windows cross is *doomed*; ``_largest_settle`` finds the largest D
under which some candidate is not.

An execution that some live candidates' bounds did not expect (outside them) recomputes those
columns from scratch and updates the others in place, whose bounds stay valid: in a few columns'
work, the bounds a reset of every column gives. Not exact by construction (``_d_relax`` gates an
update on any column moving by more than TIME_EPS, so a column may take another's sub-TIME_EPS
steps), but within TIME_EPS of it in every update of the tests (tests/test_dispatch_bounded.py
against ``_d_reset``), almost always bit for bit: on 2026-12-20 one unexecuted event's bound was
1.8e-15 off in one update.
That gate is kept as it is because decisions follow it to the last bit: gating each column on
any strict move instead (the exact fixed point, the same for every order and every set of
columns) changes 6 of the 279 recorded runs of tests/test_dispatch_golden.py, and what they decide:
in milestones-m3-a2-s5-slack9 the D-aware earliest time of P1_1.start after the epoch becomes
0.020000000000000018 for 0.02 (the any-column gate stops 1.7e-17 short of it), and the policy,
which orders options by time with no tolerance, claims P1_2.start first instead. (Nor was it
cheaper with numpy: in the slow updates a sixth to half of the columns move per step.)

Before the epoch (``_prepare``, from ``Dispatcher.prepare``) it stacks the windows ``d_bounds``
gives until the epoch, makes the copy of the bounds after it that it will work on, and its
scratch buffers, so the calls from the one that claims the epoch on stack no windows and
allocate no fresh megabytes. Every array it reads a row at a time is row-major (a cut to some
columns is taken with ``np.take``, not ``a[:, cols]``, whose rows are strided). An update gathers
the columns it works on (or reuses them, when they are the columns the last update left), puts
back only the rows it moved (the earliest times of those whose earliest times moved, the latest
of those whose latest did), and relaxes a claim stack per step: as one [row, column] array on
narrow tables, a row at a time through one row of scratch on wide ones (``STACK_WIDTH``;
``CAP_STACK_WIDTH`` for the caps), the same operations entry for entry either way. After a few rounds (``FREEZE_ROUND``) it looks for
the columns no step can change a bit of any more (``_unsettled``); when at most half are left it
goes on over those alone: the settled ones can neither move nor open a step, so the rest of the
propagation is the same operations on the same columns; it stops looking past half the columns,
as it would not go on over those alone. An update reads a touched event's window only when it can
move the bounds (``WINDOW_GATE``): one whose record slots were written, or whose S bound moved past
the row's least bound; the others' windows the bounds already hold. Which candidates cross is kept
from update to update, from the rows each moved (a crossing stays: bounds only tighten). (Candidates no claim sequence finishes
may cycle up to the Bellman-Ford bound, keeping every step open for all: at D = 500 ms most of a
propagation's rounds were theirs.)

The propagation itself runs compiled (``kernels.relax_sweeps``, numba, one signature, no fast-math,
from numba's disk cache; ``make install`` pays the compilation): the numpy steps (``_d_relax_numpy``)
made thousands of small numpy calls per update on n = 16 plans. It takes the same steps in the same
order with the same IEEE operations entry for entry (``np.minimum``/``np.maximum``'s choice on
ties and NaNs too), the same global gate, and goes on over the unsettled columns alone when they do:
the same bits (tests/test_dispatch_settle_kernel.py, on every propagation of simulated runs). It
reads every event's claim stack from one flat graph per table and D (``ClaimGraph``, built before
the epoch over the very ``paths.Edges`` the promises' distances read: one copy of the weights,
not two), whose weights it cuts to the columns worked on a stack at a time, once per set of
columns. Without numba (or with ``KERNEL`` off) the numpy steps serve. The update's reads are
compiled too, each the twin of a numpy reference here: the gather of the columns worked on
(``kernels.gather_columns``; ``_gather_numpy``) and each touched event's window read from its
folded slots, tested against a row of the bounds and applied in one call (``kernels.tighten_row``;
``_tighten_numpy``), rather than gathered into a fresh window first: on the two-arm plan's first
updates after the epoch (15,072 and 6,048 of 31,464 columns) a third of the update's time.

The part ``SettleWindows`` owns those bounds and the caches derived from them; it reads the
execution state alone, which tells it of every move onto the live candidates (``on_owe`` when
one falls due: the bounds are worked on the columns it will keep; ``on_move`` when it is made:
they are cut to them). Scratch copies over a fresh state compute the bounds after
the epoch and probe other values of D.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Collection, Sequence
from dataclasses import replace

import numpy as np

from . import kernels
from .common import TIME_EPS, BoolArray, FloatArray, IntArray
from .paths import Edges
from .slices import ALONE, Steps, drain
from .state import ExecutionState
from .table import CandidateTable

__all__ = [
    "CAP_STACK_WIDTH",
    "FREEZE_MIN",
    "FREEZE_ROUND",
    "KERNEL",
    "STACK_WIDTH",
    "WINDOW_GATE",
    "ClaimGraph",
    "SettleWindows",
    "all_doomed",
]

#: below this many columns a step of the relaxation takes a claim stack as one [row, column] array
#: (fewer numpy calls); from it a row at a time through one row of scratch (in cache). The same
#: values either way: only the cost differs
STACK_WIDTH = 3000
#: the same for the caps of latest times, whose test over a stacked [row, column] array costs less
#: than a row at a time up to wide tables (4704 columns: 7 against 11 ms for a whole update of
#: an n = 16 plan); from this width a row at a time, not to allocate megabytes per step
CAP_STACK_WIDTH = 16384
#: the round of the relaxation after which it looks for the columns that have settled, and goes on
#: over the others alone if at most half are left (a candidate no claim sequence finishes may
#: cycle to the Bellman-Ford bound, keeping every step open); on this many columns at the least
FREEZE_ROUND = 4
#: the work one step of the compiled propagation does (``_d_relax_steps``, ``slices``), in entries
#: gone through (a stack's rows times the columns): it stops at the next stack past it, inside a
#: round if need be. A whole round over the two-arm plan's ~15,000 columns left after the first
#: starts was 5-11 ms, the longest call of a run; this is about a millisecond
RELAX_WORK = 300_000
FREEZE_MIN = 64
#: an update reads the window of a touched event only when it can move the bounds (``_d_update``);
#: off, every touched event's window is read, as first written (the same values: tested)
WINDOW_GATE = True
#: the propagation (``_d_relax``) by the compiled sweeps (``kernels.relax_sweeps``) when numba is there;
#: off (or without numba), by the numpy steps (``_d_relax_numpy``, the tests' reference): the same bits
KERNEL = True


class ClaimGraph:
    """Every event's claim stack under one D in flat arrays (``paths.Edges``: the neighbours of z are
    ``ys[start[z]:start[z + 1]]``, in the stack's order, ``w`` their weights [edge, candidate] over
    every candidate of the table it was built on), and per event the events whose stacks hold it
    (``pred[first[y]:first[y + 1]]``): what the compiled propagation reads, built once per table
    and D (``_GRAPHS``). The edges are ``Edges.of`` the claim stacks, the graph the promises'
    distances read too (``RobotPromises._edges``, the same stacks: the same object); only the
    predecessors, a few integers per edge, are its own."""

    __slots__ = ("edges", "first", "pred", "__weakref__")

    def __init__(self, edges: Edges) -> None:
        n = edges.start.size - 1
        own = np.repeat(np.arange(n, dtype=np.int64), np.diff(edges.start))
        order = np.argsort(edges.ys, kind="stable")
        self.edges = edges
        self.pred: IntArray = np.ascontiguousarray(own[order], dtype=np.int64)
        self.first: IntArray = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(edges.ys, minlength=n), out=self.first[1:])


#: the reads of a window kept whole (``SettleWindows._tighten``): none, the columns themselves
_NO_READS = np.zeros(0, dtype=np.int32)

#: per table and D, its claim graph (built before the epoch, ``SettleWindows._prepare``)
_GRAPHS: weakref.WeakKeyDictionary[CandidateTable, dict[float, ClaimGraph]] = weakref.WeakKeyDictionary()


def all_doomed(bounds: tuple[FloatArray, FloatArray]) -> bool:
    """Whether every candidate's D-aware windows cross somewhere."""
    e, lt = bounds
    return bool((e > lt + TIME_EPS).any(axis=0).all())


def _cut(a: FloatArray, cols: IntArray) -> FloatArray:
    """``a[:, cols]``, row-major: the fancy index gives a column-major array, whose rows (read one
    at a time everywhere here) are strided, several times slower to go through."""
    out: FloatArray = np.take(a, cols, axis=1)
    return out


def _fits(a: np.ndarray, dtype: type[np.generic]) -> bool:
    """Whether ``a`` is a one-dimensional contiguous array of ``dtype``: what a compiled read takes."""
    return a.ndim == 1 and a.dtype == dtype and bool(a.flags.c_contiguous)


class SettleWindows:
    """Each candidate's D-aware windows, kept up to date from the execution state it reads."""

    #: above this share of the live candidates assuming otherwise of an execution, ``_d_update``
    #: recomputes every column from scratch rather than those alone (the same values either way)
    rework_share = 0.5

    def __init__(self, state: ExecutionState) -> None:
        self.state = state
        self.config = state.config
        self.settle = state.config.settle  # D
        # D-aware bounds (see ``d_bounds``): [event, candidate] earliest and latest, the executed
        # set they reflect, the columns worked on, and what is derived from them
        self._d_e: FloatArray | None = None
        self._d_lt: FloatArray | None = None
        self._d_done: BoolArray | None = None
        self._d_cols: IntArray | None = None
        self._d_doomed: tuple[bytes, BoolArray] | None = None
        #: per candidate, whether its D-aware windows cross (``_d_crossed``), kept up to date by the
        #: updates (None: to be computed)
        self._crossed: BoolArray | None = None
        self._d_plain: tuple[bytes, FloatArray, FloatArray] | None = None
        self._d_in: list[set[int]] | None = None
        self._d_stacks: dict[int, tuple[IntArray, FloatArray]] = {}  # claim stacks on the live columns
        self._row: FloatArray | None = None  # one row of scratch (``_floor``, ``_cap_rows``)
        self._pages: FloatArray | None = None  # the worked columns' bounds, gathered (``_gather``)
        self._worked: tuple[IntArray, FloatArray, FloatArray] | None = None  # (columns, their bounds) as last updated
        self._spare: tuple[FloatArray, FloatArray] | None = None  # the bounds after the epoch, copied (``_prepare``)
        #: the state's S bounds (lb_s, ub_s) as the bounds last took in every window (``_d_update``)
        self._seen_s: tuple[FloatArray, FloatArray] | None = None
        #: the events whose earliest and latest times the last ``_d_relax`` moved
        self._relaxed: tuple[set[int], set[int]] = (set(), set())
        #: the claim graph the compiled propagation reads, and the current table's columns in it (``_claim_graph``)
        self._graph: tuple[ClaimGraph, IntArray | None] | None = None
        self._floors: FloatArray | None = None  # the compiled propagation's floors, scratch (``_floor_rows``)
        #: the columns the weights were last cut to, and the cut (``_cut_weights``)
        self._wcut: tuple[IntArray, IntArray | None, FloatArray, BoolArray] | None = None
        self._waiters: list[list[tuple[int, int]]] | None = None  # per event, the stacks that hold it (``_waiting_on``)
        state.on_move.append(self._moved)
        state.on_owe.append(self._owe)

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
        t = self.state.table
        act = int(t.act_of_event[z])
        if act < 0:
            # a milestone rides in the claim of what it waits for, unless the candidate forces it
            # to one instant with an activity's event: then it comes in that event's claim
            rides: BoolArray | bool = np.ones(t.K, dtype=bool)
            for y in t.partners[z]:
                if t.act_of_event[y] >= 0:
                    rides &= t.group[y] != t.group[z]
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
        cache = self.state.table.claim_cache
        hit: tuple[IntArray, FloatArray] | None = self.state.table.cached("claim_cache", (self.settle, z))
        if hit is None:
            out = self._claim_edges(z)
            ys = np.array([y for y, _ in out], dtype=np.int64)
            w = np.stack([w for _, w in out]) if out else np.zeros((0, self.state.table.K))
            hit = cache[(self.settle, z)] = (ys, w)
        elif not hit[1].flags.c_contiguous:
            # a stack cut along its columns (``a[:, ks]``) comes column-major: its rows, which
            # ``_d_relax`` reads one at a time, are strided; laid out row-major once (same values)
            hit = cache[(self.settle, z)] = (hit[0], np.ascontiguousarray(hit[1]))
        return hit

    def behind(self) -> bool:
        """Whether the next ``d_bounds`` updates the bounds (an execution since the last one)."""
        return bool(self.state.executed[self.state.table.epoch]) and (
            self._d_e is None or self._d_done is None or bool((self._d_done != self.state.executed).any())
        )

    def d_bounds(self) -> tuple[FloatArray, FloatArray, BoolArray]:
        """``d_bounds_steps`` in one go."""
        return drain(self.d_bounds_steps())

    def d_bounds_steps(self) -> Steps[tuple[FloatArray, FloatArray, BoolArray]]:
        """D-aware windows: per [event, candidate] the earliest and latest time any claim can give it,
        and the candidates no claim sequence can finish any more ("doomed").

        The candidate's bounds propagated over its whole network with the tightened edges of
        ``_claim_edges`` (Bellman-Ford over the unexecuted events), so a chain of claims that each
        need D of notice is seen however long it is; a candidate whose windows cross is doomed.

        The epoch is always at 0, so the bounds right after it are the table's, for a given D:
        computed once, at ``start``. Then they are kept up to date over the live candidates only:
        an execution only adds constraints (an event fixed at its time, the windows it
        tightens), so the bounds before it stay valid and only what it changed is propagated.
        The candidates whose bounds put an event just executed outside them assumed otherwise
        (often doomed ones: a few hundred of 15,000): their columns alone are recomputed from
        scratch (``_d_rework``), the others updated in place; every column when most are.

        In steps (``slices``): an update yields before its propagation and between the propagation's
        pieces (``RELAX_WORK`` entries each, cut inside a round if need be), each a call of its own.
        """
        t = self.state.table
        if not self.state.executed[t.epoch]:
            # before the epoch no event has a time: there is nothing for the bounds to add
            key = self.state.executed.tobytes()
            if self._d_plain is None or self._d_plain[0] != key:
                self._d_plain = (key, *self._windows())
            return self._d_plain[1], self._d_plain[2], np.zeros(t.K, dtype=bool)
        self._d_plain = None  # the windows before the epoch: not needed again
        if self._d_e is None:
            spare = self._spare or (self._d_base()[0].copy(), self._d_base()[1].copy())
            self._d_e, self._d_lt = spare
            self._spare = None
            self._d_done = np.zeros(t.n, dtype=bool)
            self._d_done[t.epoch] = True
            self._crossed = None
            # the bounds after the epoch hold every window then: if nothing else is executed yet,
            # those are the state's now
            only = int(self.state.executed.sum()) == 1
            self._seen_s = (self.state.lb_s.copy(), self.state.ub_s.copy()) if only else None
            owed = self.state._owed
            self._d_cols = np.flatnonzero(owed[-1]) if owed else np.arange(t.K)
        assert self._d_done is not None and self._d_e is not None and self._d_lt is not None
        if (self._d_done != self.state.executed).any():
            yield from self._d_update_steps()
        key = self.state.alive.tobytes()
        if self._d_doomed is None or self._d_doomed[0] != key:
            self._d_doomed = (key, self.state.alive & self._d_crossed())
        return self._d_e, self._d_lt, self._d_doomed[1]

    def _d_crossed(self) -> BoolArray:
        """The candidates whose D-aware windows cross somewhere, among the columns worked on (which
        hold every live candidate; the others' flags are no matter); row by row, so no [event,
        candidate] temporaries. Kept, and updated by ``_d_update`` on the rows it moved."""
        if self._crossed is None:
            self._crossed = self._d_crossed_now()
        return self._crossed

    def _d_crossed_now(self) -> BoolArray:
        """``_d_crossed`` from the bounds as they are."""
        e, lt, cols = self._d_e, self._d_lt, self._d_cols
        assert e is not None and lt is not None and cols is not None
        t = self.state.table
        crossed = np.zeros(t.K, dtype=bool)
        if cols.size == t.K:
            for x in range(t.n):
                crossed |= e[x] > lt[x] + TIME_EPS
        else:
            # the columns as the last update gathered them, if nothing has changed them since
            w = self._worked
            e_c, lt_c = (w[1], w[2]) if w is not None and w[0] is cols else (_cut(e, cols), _cut(lt, cols))
            sub = np.zeros(cols.size, dtype=bool)
            for x in range(t.n):
                sub |= e_c[x] > lt_c[x] + TIME_EPS
            crossed[cols] = sub
        return crossed

    def _prepare(self) -> None:
        """Before the epoch (``start``): the copy of the bounds after it that ``d_bounds`` will work on,
        made now (some megabytes of fresh pages) rather than in the call that executes the epoch; and
        the windows ``d_bounds`` gives before the epoch (every event's, as nothing executed bounds
        them yet), which the call that claims the epoch would otherwise stack."""
        if not self.state.executed[self.state.table.epoch] and self._d_plain is None:
            self._d_plain = (self.state.executed.tobytes(), *self._windows())
        if self._d_e is None and self.state.table.K:
            e, lt = self._d_base()
            self._spare = (e.copy(), lt.copy())
            self._pages = np.empty((2, e.size))
            self._pages.fill(0.0)  # written now, so its pages are there when gathered into
            if KERNEL and kernels.relax_sweeps is not None:
                self._claim_graph()  # built by ``_d_base`` already, on this table: taken from there
                self._floor_rows(*e.shape).fill(0.0)

    def _d_base(self) -> tuple[FloatArray, FloatArray]:
        """The D-aware bounds just after the epoch, every candidate alive (cached on the table per D)."""
        t = self.state.table
        hit = t.d_cache.get(self.settle)
        if hit is None:
            scratch = SettleWindows(ExecutionState(t, replace(self.config, reroot=0.0)))
            scratch._graph = self._graph  # the same table and D
            scratch.state._apply([t.epoch], [self.state.me], 0.0, scratch.state.alive.copy())
            scratch._d_cols = np.arange(t.K)
            e, lt = scratch._d_reset()
            hit = t.d_cache[self.settle] = (e, lt)
        return hit

    def _windows(self) -> tuple[FloatArray, FloatArray]:
        """Every event's per-candidate window, stacked: [event, candidate] lower and upper bounds."""
        t = self.state.table
        lo = np.empty((t.n, t.K))
        hi = np.empty((t.n, t.K))
        for x in range(t.n):
            lo[x], hi[x] = self.state.window(x)
        return lo, hi

    def _d_reset(self) -> tuple[FloatArray, FloatArray]:
        """``_d_reset_steps`` in one go."""
        return drain(self._d_reset_steps())

    def _d_reset_steps(self) -> Steps[tuple[FloatArray, FloatArray]]:
        """The D-aware bounds from scratch: the windows, propagated from every unexecuted event."""
        self.state.spend(3 * self.state.table.n)
        e, lt = self._d_e, self._d_lt = self._windows()
        self._floor_waits(e, np.flatnonzero(self.state.executed).tolist(), self._claim_stack)
        self._seen_s = (self.state.lb_s.copy(), self.state.ub_s.copy())
        self._crossed = None
        self._worked = None
        self._d_done = self.state.executed.copy()
        self._d_doomed = None
        yield from self._d_relax_steps(set(np.flatnonzero(~self.state.executed).tolist()))
        return e, lt

    def _d_update(self) -> None:
        """``_d_update_steps`` in one go."""
        drain(self._d_update_steps())

    def _d_update_steps(self) -> Steps[None]:
        """The bounds updated for the executions since the last update (``d_bounds_steps``)."""
        t = self.state.table
        e, lt, done, cols = self._d_e, self._d_lt, self._d_done, self._d_cols
        assert e is not None and lt is not None and done is not None and cols is not None
        if 2 * int(self.state.alive.sum()) < cols.size:  # work on the live candidates only
            cols = self._d_cols = np.flatnonzero(self.state.alive)
            self._d_stacks = {}
        self.state.spend(2 * t.n, cols.size)  # the update, and the propagation after it
        new = np.flatnonzero(self.state.executed & ~done)
        every = cols.size == t.K
        # the columns worked on, gathered once for the update and the propagation (or as the last
        # update left them, if they are the same columns: nothing else writes the bounds meanwhile)
        kept = self._worked
        e_c, lt_c = (e, lt) if every else (kept[1], kept[2]) if kept is not None and kept[0] is cols else self._gather(cols)
        self._worked = None  # its buffers are about to be written
        # the live candidates whose bounds assumed otherwise of an event just executed
        live = self.state.alive if every else self.state.alive[cols]
        bad = np.zeros(cols.size, dtype=bool)
        for x in new.tolist():
            here = float(self.state.time[x])
            bad |= (e_c[x] > here + TIME_EPS) | (lt_c[x] < here - TIME_EPS)
        bad &= live
        n_bad = int(bad.sum())
        if n_bad and n_bad > self.rework_share * int(live.sum()):
            yield from self._d_reset_steps()  # most of them: starting again everywhere costs no more
            return
        later, earlier = set(), set()
        folds_lb = {y for z in new.tolist() for y in t.lb_touch[z]}
        folds_ub = {y for z in new.tolist() for y in t.ub_touch[z]}
        seen = self._seen_s if WINDOW_GATE else None
        st = self.state
        for x in sorted({y for z in new.tolist() for y in t.touches[z]}):
            # a window is max(lb_s, its fold) (min for the upper side); what the last update saw of
            # it the bounds already hold to TIME_EPS, and bounds only tighten: with its fold
            # unchanged (none of its slots written since), only a rise of lb_s past some column's
            # bound can open the test, which is then lb_s against the row's least bound, exactly
            # (fl(e + eps) is monotone in e; NaN columns pass neither way). Else the whole window
            lo_open = (
                seen is None
                or x in folds_lb
                or (st.lb_s[x] != seen[0][x] and bool(st.lb_s[x] > np.fmin.reduce(e_c[x]) + TIME_EPS))
            )
            hi_open = (
                seen is None
                or x in folds_ub
                or (st.ub_s[x] != seen[1][x] and bool(st.ub_s[x] < np.fmax.reduce(lt_c[x]) - TIME_EPS))
            )
            if not (lo_open or hi_open):
                continue
            if not every:  # each side that can move, read on the columns worked on and tested at once
                if lo_open and self._tighten(x, 0, cols, e_c[x]):
                    earlier.add(x)
                if hi_open and self._tighten(x, 1, cols, lt_c[x]):
                    later.add(x)
                continue
            lb, ub = st.window(x)
            if lo_open and (lb > e_c[x] + TIME_EPS).any():
                np.maximum(e_c[x], lb, out=e_c[x])
                earlier.add(x)
            if hi_open and (ub < lt_c[x] - TIME_EPS).any():
                np.minimum(lt_c[x], ub, out=lt_c[x])
                later.add(x)
        earlier |= self._floor_waits(e_c, new.tolist(), self._d_stack)
        self._seen_s = (st.lb_s.copy(), st.ub_s.copy())
        self._d_done = self.state.executed.copy()
        self._d_doomed = None
        yield ALONE  # the propagation, in calls of its own
        yield from self._d_relax_steps(later, earlier, (e_c, lt_c))
        rose, fell = self._relaxed[0] | earlier, self._relaxed[1] | later
        if n_bad:  # those columns from scratch; the others' bounds stay valid and were updated
            idx = np.flatnonzero(bad)
            e_c[:, idx], lt_c[:, idx] = self._d_rework(cols[idx])
        if not every:
            # put back what changed: the events it moved, and the columns worked from scratch (the
            # other rows hold what they were gathered from)
            if n_bad:
                e[:, cols[idx]] = e_c[:, idx]
                lt[:, cols[idx]] = lt_c[:, idx]
            for x in sorted(rose):
                e[x, cols] = e_c[x]
            for x in sorted(fell):
                lt[x, cols] = lt_c[x]
            self._worked = (cols, e_c, lt_c)  # the same values as those columns now, until the next change
        if self._crossed is not None:
            # earliest times only rose and latest only fell, so a crossing stays: the rows moved
            # can only add some; the columns worked from scratch are looked at whole
            sub = np.zeros(cols.size, dtype=bool)
            for x in sorted(rose | fell):
                sub |= e_c[x] > lt_c[x] + TIME_EPS
            if n_bad:
                anew = np.zeros(idx.size, dtype=bool)
                for x in range(t.n):
                    anew |= e_c[x, idx] > lt_c[x, idx] + TIME_EPS
                sub[idx] = anew
                self._crossed[cols[idx]] = False
            self._crossed[cols] |= sub

    def _tighten(self, x: int, side: int, cols: IntArray, row: FloatArray) -> bool:
        """``row`` (the D-aware earliest times of ``x`` on the columns ``cols``, ``side`` 0; its latest
        times, 1) tightened by ``x``'s window there if that is past it by more than TIME_EPS in some
        column (True), else left as it is (False): ``_tighten_numpy`` in one compiled pass
        (``kernels.tighten_row``), which reads the window from the folded slots (or from the window
        kept, ``ExecutionState.window``) without gathering it first: the same bits."""
        tighten = kernels.tighten_row
        if tighten is None or not row.flags.c_contiguous:
            return self._tighten_numpy(x, side, cols, row)
        st = self.state
        at = np.ascontiguousarray(cols, dtype=np.int64)
        hit = st._window_cache.get(x)
        if hit is not None:  # the window as kept, S bound and all: read at the columns
            src, reads, s, folded = hit[side], _NO_READS, 0.0, False
        else:
            of = st.table.lb_of[x] if side == 0 else st.table.ub_of[x]
            src, reads, s, folded = st._folded(x)[side], of.cand, float(st.lb_s[x] if side == 0 else st.ub_s[x]), True
        if not (_fits(src, np.float64) and _fits(reads, np.int32) and row.dtype == np.float64):
            return self._tighten_numpy(x, side, cols, row)  # the kernel has one signature: numpy serves the rest
        return bool(tighten(src, reads, at, s, folded, row, float(TIME_EPS), side == 0))

    def _tighten_numpy(self, x: int, side: int, cols: IntArray, row: FloatArray) -> bool:
        """``_tighten`` by numpy passes, the reference: the side's window read as ``_lower_at`` and
        ``ExecutionState.upper_at`` read it, tested, and applied by ``np.maximum`` / ``np.minimum``."""
        if side == 0:
            lb = self._lower_at(x, cols)
            if not (lb > row + TIME_EPS).any():
                return False
            np.maximum(row, lb, out=row)
            return True
        ub = self.state.upper_at(x, cols)
        if not (ub < row - TIME_EPS).any():
            return False
        np.minimum(row, ub, out=row)
        return True

    def _lower_at(self, x: int, cols: IntArray) -> FloatArray:
        """The lower half of ``state.window_at(x, cols)``, by the same operations (``upper_at`` is the
        other half)."""
        st = self.state
        hit = st._window_cache.get(x)
        if hit is not None:
            out: FloatArray = hit[0][cols]
            return out
        lb: FloatArray = np.maximum(st.lb_s[x], st._folded(x)[0][st._reads_at(x, 0, cols)])
        return lb

    def _d_rework(self, sub: IntArray) -> tuple[FloatArray, FloatArray]:
        """The D-aware bounds of the columns ``sub`` alone from scratch, as ``_d_reset`` computes
        them for every column worked on: their windows, propagated from every unexecuted event."""
        n = self.state.table.n
        e, lt = np.empty((n, sub.size)), np.empty((n, sub.size))
        for x in range(n):
            e[x], lt[x] = self.state.window_at(x, sub)
        kept = self._d_cols, self._d_stacks, self._wcut
        self._d_cols, self._d_stacks = sub, {}  # the claim stacks of these columns, for this alone
        try:
            self._floor_waits(e, np.flatnonzero(self.state.executed).tolist(), self._d_stack)
            self._d_relax(set(np.flatnonzero(~self.state.executed).tolist()), None, (e, lt))
        finally:
            self._d_cols, self._d_stacks, self._wcut = kept
        return e, lt

    def _d_stack(self, z: int) -> tuple[IntArray, FloatArray]:
        """``_claim_stack(z)`` restricted to the columns being worked on."""
        cols = self._d_cols
        assert cols is not None
        if cols.size == self.state.table.K:
            return self._claim_stack(z)
        hit = self._d_stacks.get(z)
        if hit is None:
            ys, w = self._claim_stack(z)
            hit = self._d_stacks[z] = (ys, _cut(w, cols))
        return hit

    def _floor_waits(
        self, e: FloatArray, sources: Sequence[int], stack: Callable[[int], tuple[IntArray, FloatArray]]
    ) -> set[int]:
        """Raise the earliest times ``e`` of the pending events that wait on an executed event of
        ``sources``: such an event is claimed once that one has executed (``enabled``), so it comes
        at least D after it, as its claim edge says (t_z >= t_y - w). The propagation runs over the
        pending events alone (``_d_relax``), so this first step from an executed one is taken here.
        Only the columns raised by more than TIME_EPS move. Returns the events raised."""
        st = self.state
        raised: set[int] = set()
        for y in sorted(sources):
            for z, r in self._waiting_on(y):
                if st.executed[z]:
                    continue
                floor = st.time[y] - stack(z)[1][r]
                up = floor > e[z] + TIME_EPS
                if up.any():
                    e[z] = np.where(up, floor, e[z])
                    raised.add(z)
        return raised

    def _waiting_on(self, y: int) -> list[tuple[int, int]]:
        """The events whose claim stack holds ``y``, each with ``y``'s row in it (a cut table's stacks
        are its origin's with fewer columns: the same rows)."""
        if self._waiters is None:
            t = self.state.table
            self._waiters = [[] for _ in range(t.n)]
            for z in range(t.n):
                for r, v in enumerate(self._claim_stack(z)[0].tolist()):
                    self._waiters[v].append((z, r))
        return self._waiters[y]

    def _d_relax(
        self, later: set[int], earlier: set[int] | None = None, worked: tuple[FloatArray, FloatArray] | None = None
    ) -> set[int]:
        """``_d_relax_steps`` in one go."""
        return drain(self._d_relax_steps(later, earlier, worked))

    def _d_relax_steps(
        self, later: set[int], earlier: set[int] | None = None, worked: tuple[FloatArray, FloatArray] | None = None
    ) -> Steps[set[int]]:
        """``_d_relax_numpy`` by the compiled sweeps (``kernels.relax_sweeps``) over the claim graph of the
        table and D (``_claim_graph``), the same bits; by the numpy steps without numba (or
        ``KERNEL`` off). The sweeps do ``RELAX_WORK`` entries at a time, yielding ``ALONE``
        between them (``slices``): the kernel keeps what it needs to go on, so the rounds and their
        bits are those of one call."""
        cols = self._d_cols
        relax = kernels.relax_sweeps
        if not KERNEL or relax is None:
            return self._d_relax_numpy(later, earlier, worked)
        t = self.state.table
        e, lt, every = self._relax_inputs(worked)
        assert self._d_e is not None and self._d_lt is not None and cols is not None
        if not (e.flags.c_contiguous and lt.flags.c_contiguous and e.dtype == lt.dtype == np.float64):
            return self._d_relax_numpy(later, earlier, worked)  # pragma: no cover - every caller's arrays are
        graph, ks = self._claim_graph()
        wcols = np.ascontiguousarray(cols if ks is None else ks[cols], dtype=np.int64)
        pending = np.ascontiguousarray(~self.state.executed, dtype=np.bool_)
        down = np.zeros(t.n, dtype=np.bool_)
        down[list(later)] = True
        up = np.zeros(t.n, dtype=np.bool_)
        up[list(later if earlier is None else earlier)] = True
        rose = np.zeros(t.n, dtype=np.bool_)
        fell = np.zeros(t.n, dtype=np.bool_)
        g = graph.edges
        floors = self._floor_rows(t.n, e.shape[1])
        wk, cut = self._cut_weights(graph, ks, cols)
        # what the sweeps keep between their calls, and room for the columns they go on over alone
        # (at most half: pages that are never written are never there)
        has = np.zeros(t.n, dtype=np.bool_)
        seen = np.zeros(t.n, dtype=np.int64)
        raised = np.full(t.n, -1, dtype=np.int64)
        ctl = np.zeros(9, dtype=np.int64)
        carry = np.zeros(2 * t.n, dtype=np.bool_)
        m, half = e.shape[1], e.shape[1] // 2 + 1
        spare = np.empty(3 * t.n * half)
        spare_w = np.empty(g.w.shape[0] * half)
        spare_i = np.empty(m + half, dtype=np.int64)
        spare_cut = np.zeros(g.w.shape[0], dtype=np.bool_)
        while True:
            relax(
                e,
                lt,
                g.ys,
                g.start,
                g.w,
                wcols,
                graph.first,
                graph.pred,
                pending,
                down,
                up,
                float(TIME_EPS),
                STACK_WIDTH,
                FREEZE_ROUND,
                FREEZE_MIN,
                floors,
                wk,
                cut,
                rose,
                fell,
                has,
                seen,
                raised,
                ctl,
                RELAX_WORK,
                spare,
                spare_w,
                spare_i,
                spare_cut,
                carry,
            )
            if ctl[5]:
                break
            yield ALONE
        self._relaxed = (set(np.flatnonzero(rose).tolist()), set(np.flatnonzero(fell).tolist()))
        if not every:
            self._d_e[:, cols] = e
            self._d_lt[:, cols] = lt
        return self._relaxed[0] | self._relaxed[1]

    def _relax_inputs(self, worked: tuple[FloatArray, FloatArray] | None) -> tuple[FloatArray, FloatArray, bool]:
        """The bounds a relaxation works on: ``worked`` as given, else the D-aware bounds on the
        update's columns; and whether they span every column (nothing to put back)."""
        cols = self._d_cols
        assert self._d_e is not None and self._d_lt is not None and cols is not None
        if worked is not None:
            return worked[0], worked[1], True
        if cols.size == self.state.table.K:
            return self._d_e, self._d_lt, True
        return _cut(self._d_e, cols), _cut(self._d_lt, cols), False

    def _claim_graph(self) -> tuple[ClaimGraph, IntArray | None]:
        """The claim graph under D of the table these bounds began on (built once per table and D,
        shared as the stacks are), and the current table's candidates among its columns (None: the
        same table): after a move onto a cut table it serves as it is, read on the kept columns
        (a cut table's stacks are its origin's, cut)."""
        if self._graph is None:
            t = self.state.table
            by_d = _GRAPHS.setdefault(t, {})
            hit = by_d.get(self.settle)
            if hit is None:
                hit = by_d[self.settle] = ClaimGraph(Edges.of(t.n, t.K, self._claim_stack))
            self._graph = (hit, None)
        return self._graph

    def _cut_weights(self, graph: ClaimGraph, ks: IntArray | None, cols: IntArray) -> tuple[FloatArray, BoolArray]:
        """The compiled propagation's weights of the columns ``cols`` ([edge, column]) and which of
        their rows are cut yet (it cuts a stack's rows when it first takes the stack): the graph's
        own when ``cols`` are all of its columns; else kept while the columns worked on are the
        same, so each row is cut once per set of columns, as the numpy steps cut their stacks."""
        w = graph.edges.w
        if ks is None and cols.size == w.shape[1]:
            return w, np.ones(w.shape[0], dtype=np.bool_)
        hit = self._wcut
        if hit is None or hit[0] is not cols or hit[1] is not ks:
            hit = self._wcut = (cols, ks, np.empty((w.shape[0], cols.size)), np.zeros(w.shape[0], dtype=np.bool_))
        return hit[2], hit[3]

    def _floor_rows(self, n: int, m: int) -> FloatArray:
        """[event, column] scratch for the compiled propagation's floors (kept between calls)."""
        buf = self._floors
        if buf is None or buf.size < n * m:
            buf = self._floors = np.empty(n * m)
        out: FloatArray = buf[: n * m].reshape(n, m)
        return out

    def _d_relax_numpy(
        self, later: set[int], earlier: set[int] | None = None, worked: tuple[FloatArray, FloatArray] | None = None
    ) -> set[int]:
        """Propagate over the claim edges among unexecuted events: latest times from the events in
        ``later`` (their latest time changed), earliest times from those in ``earlier`` (default:
        the same events). The two are separate shortest-path problems; only crossing joins them.
        ``worked``: the bounds of the columns worked on, gathered by the caller, who puts them back.
        Returns the events whose rows it changed.

        Each step takes a whole claim stack at once, as [row, column] arrays: one event's latest
        time capping every event of its stack, one event's earliest time raised by every event it
        waits on. The same operations, entry for entry, as a row at a time: the rows of one stack
        are distinct events, none the one whose stack it is, so no row of a step reads another's
        result; and a maximum over the rows is the maximum taken row after row (see ``_floor``)."""
        cols = self._d_cols
        e, lt, every = self._relax_inputs(worked)
        assert self._d_e is not None and self._d_lt is not None and cols is not None
        pending = ~self.state.executed
        into = self._d_into()
        down, up = set(later), set(later if earlier is None else earlier)
        changed: set[int] = set()
        rose, fell = self._relaxed = (set(), set())  # the events whose earliest, latest times it moved
        # per event z: the floor its stack gave when last taken, and when; when each event was raised
        floors: dict[int, FloatArray] = {}
        seen: dict[int, int] = {}
        raised = np.full(self.state.table.n, -1, dtype=np.int64)
        step = 0
        rounds = int(pending.sum()) + 1  # a doomed candidate may cycle: Bellman-Ford's bound
        stack: Callable[[int], tuple[IntArray, FloatArray]] = self._d_stack
        whole: tuple[FloatArray, FloatArray, IntArray] | None = None  # the arrays, while working on some columns
        done_rounds = 0
        capping: dict[int, tuple[IntArray, FloatArray] | None] = {}  # per event, its stack's pending rows
        while (down or up) and rounds > 0:
            rounds -= 1
            done_rounds += 1
            if done_rounds == FREEZE_ROUND and whole is None and e.shape[1] >= 2 * FREEZE_MIN:
                live = self._unsettled(e, lt, pending, floors, e.shape[1] // 2, {*down, *up})
                if live.size <= e.shape[1] // 2:
                    # the other columns are settled: no step of any stack changes a bit of them
                    # (checked for every stack: a cap or a floor taken now leaves them as they
                    # are), and so none ever will in this call, since nothing of theirs moves.
                    # Nor can they open a step (that needs a move by more than TIME_EPS), so the
                    # steps the rest of the propagation takes are those the unsettled columns
                    # open: it goes on over those columns alone, the same operations on them
                    whole = (e, lt, live)
                    e, lt = _cut(e, live), _cut(lt, live)
                    floors = {z: f[live] for z, f in floors.items()}
                    stack = self._stacks_on(live)
                    capping = {}

            nxt: set[int] = set()
            for a in sorted(down):
                if pending[a]:  # a's latest time caps the events it must not come before by much
                    if a not in capping:  # its stack's pending rows, cut once per propagation
                        ys, w = stack(a)
                        on = pending[ys]
                        capping[a] = None if not on.any() else (ys, w) if on.all() else (ys[on], w[on])
                    mine = capping[a]
                    if mine is None:
                        continue
                    ys, w = mine
                    if lt.shape[1] >= CAP_STACK_WIDTH:
                        moved = self._cap_rows(lt, a, ys, w)
                    else:
                        caps = lt[a] + w
                        now = lt[ys]
                        hit = (caps < now - TIME_EPS).any(axis=1)
                        if not hit.any():
                            continue
                        if not hit.all():
                            ys, caps, now = ys[hit], caps[hit], now[hit]
                        lt[ys] = np.minimum(now, caps)
                        moved = ys.tolist()
                    nxt.update(moved)
                    changed.update(moved)
                    fell.update(moved)
            down = nxt
            nxt = set()
            # an event's earliest time is pushed by every event it waits on: taken over its whole
            # claim stack at once, for the events waiting on one whose earliest time changed
            for z in sorted({z for a in up for z in into[a] if pending[z]}):
                ys, w = stack(z)
                floor = floors.get(z)
                if floor is None:
                    floor = self._floor(e, ys, w)
                else:  # earliest times only rise and a max is exact: add the rows raised since
                    rows = np.flatnonzero(raised[ys] > seen[z])
                    if not rows.size:
                        continue  # the same floor, which z's earliest times already hold
                    self._floor(e, ys, w, floor, rows)
                step += 1
                floors[z], seen[z] = floor, step
                if (floor > e[z] + TIME_EPS).any():
                    np.maximum(e[z], floor, out=e[z])
                    raised[z] = step
                    nxt.add(z)
                    changed.add(z)
                    rose.add(z)
            up = nxt
        if whole is not None:  # the unsettled columns back into the arrays
            whole[0][:, whole[2]] = e
            whole[1][:, whole[2]] = lt
            e, lt = whole[0], whole[1]
        if not every:
            self._d_e[:, cols] = e
            self._d_lt[:, cols] = lt
        return changed

    def _stacks_on(self, live: IntArray) -> Callable[[int], tuple[IntArray, FloatArray]]:
        """``_d_stack`` further cut to the columns ``live`` of those worked on (each cut once)."""
        cut: dict[int, tuple[IntArray, FloatArray]] = {}

        def stack(z: int) -> tuple[IntArray, FloatArray]:
            hit = cut.get(z)
            if hit is None:
                ys, w = self._d_stack(z)
                hit = cut[z] = (ys, _cut(w, live))
            return hit

        return stack

    def _unsettled(
        self,
        e: FloatArray,
        lt: FloatArray,
        pending: BoolArray,
        floors: dict[int, FloatArray],
        limit: int | None = None,
        first: Collection[int] = (),
    ) -> IntArray:
        """The columns some step of the propagation would still change a bit of: a cap of some
        event's latest times (``np.minimum`` of them and the cap) or the floor of some event's
        earliest times (``np.maximum``, with the floor of its whole stack as it is now, and with the
        floor kept for it, which is at most that). Past ``limit`` columns it stops looking (the
        caller then goes on over every column: which of the others move is no matter to it);
        the events ``first`` (the ones still stepping, likeliest to move) are looked at first."""
        moves = np.zeros(e.shape[1], dtype=bool)
        rest = [a for a in np.flatnonzero(pending).tolist() if a not in first]
        for a in [*sorted(a for a in first if pending[a]), *rest]:
            if limit is not None and np.count_nonzero(moves) > limit:
                break
            ys, w = self._d_stack(a)
            if not ys.size:
                continue
            on = pending[ys]
            if on.any():
                now = lt[ys[on]]
                low = np.minimum(now, lt[a] + w[on])
                moves |= (low.view(np.uint64) != now.view(np.uint64)).any(axis=0)
            top = self._floor(e, ys, w)
            bits = e[a].view(np.uint64)
            moves |= np.maximum(e[a], top).view(np.uint64) != bits
            kept = floors.get(a)
            if kept is not None:
                moves |= np.maximum(e[a], kept).view(np.uint64) != bits
        return np.flatnonzero(moves)

    def _cap_rows(self, lt: FloatArray, a: int, ys: IntArray, w: FloatArray) -> list[int]:
        """``lt[a]`` capping the latest times of the events ``ys`` (a's pending stack rows ``w``) a
        row at a time through one row of scratch, for wide arrays: the stacked step's operations,
        entry for entry (a is none of ``ys``, which are distinct). Returns the events it moved."""
        cap = self._scratch_row(lt.shape[1])
        moved = []
        for i, y in enumerate(ys.tolist()):
            np.add(lt[a], w[i], out=cap)
            if (cap < lt[y] - TIME_EPS).any():
                np.minimum(lt[y], cap, out=lt[y])
                moved.append(y)
        return moved

    def _floor(
        self, e: FloatArray, ys: IntArray, w: FloatArray, into: FloatArray | None = None, rows: IntArray | None = None
    ) -> FloatArray:
        """The floor the rows ``rows`` (default: all) of a claim stack (``ys``, ``w``) put under an
        event's earliest times, per column the largest ``e[y] - w[y]`` (raised into ``into`` if given).
        Each entry is one subtraction, the maximum taken row after row into the running result;
        for narrow arrays of several rows as one [row, column] reduction, which numpy makes row
        after row too, each row into the running result (ties and NaNs come out the same, bit for
        bit: tested against the loop with signed zeros and NaNs)."""
        m = e.shape[1]
        idx = range(ys.size) if rows is None else rows.tolist()
        if m < STACK_WIDTH and len(idx) > 2:
            top: FloatArray = np.maximum.reduce(e[ys] - w if rows is None else e[ys[rows]] - w[rows], axis=0)
            if into is None:
                return top
            np.maximum(into, top, out=into)
            return into
        tmp = self._scratch_row(m)
        it = iter(idx)
        if into is None:
            i = next(it)
            into = np.subtract(e[ys[i]], w[i])
        for i in it:
            np.subtract(e[ys[i]], w[i], out=tmp)
            np.maximum(into, tmp, out=into)
        return into

    def _scratch_row(self, width: int) -> FloatArray:
        tmp = self._row
        if tmp is None or tmp.shape[0] != width:
            tmp = self._row = np.empty(width)
        return tmp

    def _gather(self, cols: IntArray) -> tuple[FloatArray, FloatArray]:
        """The D-aware bounds of the columns ``cols``, gathered into buffers kept between calls (the
        size of the whole table, made before the epoch, ``_prepare``): no fresh pages per update.
        By the compiled copy (``kernels.gather_columns``) where numba is there, else ``_gather_numpy``:
        the same values."""
        assert self._d_e is not None and self._d_lt is not None
        gather = kernels.gather_columns
        e, lt = self._d_e, self._d_lt
        if gather is None or not (e.flags.c_contiguous and lt.flags.c_contiguous and e.dtype == lt.dtype == np.float64):
            return self._gather_numpy(cols)
        e_c, lt_c = self._page_buffers(cols.size)
        gather(e, lt, np.ascontiguousarray(cols, dtype=np.int64), e_c, lt_c)
        return e_c, lt_c

    def _gather_numpy(self, cols: IntArray) -> tuple[FloatArray, FloatArray]:
        """``_gather`` by numpy, the reference: a take along each row."""
        assert self._d_e is not None and self._d_lt is not None
        e_c, lt_c = self._page_buffers(cols.size)
        for x in range(self._d_e.shape[0]):  # row by row: a take along rows is the fast one
            np.take(self._d_e[x], cols, out=e_c[x])
            np.take(self._d_lt[x], cols, out=lt_c[x])
        return e_c, lt_c

    def _page_buffers(self, m: int) -> tuple[FloatArray, FloatArray]:
        """[event, column] views of ``m`` columns into the gather's buffers (``_pages``), grown if short."""
        assert self._d_e is not None
        n = self._d_e.shape[0]
        if self._pages is None or self._pages.shape[1] < n * m:
            self._pages = np.empty((2, n * m))
        return self._pages[0, : n * m].reshape(n, m), self._pages[1, : n * m].reshape(n, m)

    def _d_into(self) -> list[set[int]]:
        """Per event y, the events z with a claim edge z -> y (whose earliest time y can push)."""
        if self._d_in is None:
            into: list[set[int]] = [set() for _ in range(self.state.table.n)]
            for z in range(self.state.table.n):
                for y in self._claim_stack(z)[0].tolist():
                    into[y].add(z)
            self._d_in = into
        return self._d_in

    def _largest_settle(self) -> float | None:
        """The largest settle interval (to about 0.1%) under which some candidate is not doomed."""
        t, c = self.state.table, self.config

        def works(d: float) -> bool:
            probe = SettleWindows(
                ExecutionState(t, replace(c, settle=d, loss_timeout=max(c.loss_timeout, c.heartbeat * 2), reroot=0.0))
            )
            ok = not all_doomed(probe._d_base())
            t.d_cache.pop(d, None)  # a probe: not worth its memory
            if d != self.settle:
                _GRAPHS.get(t, {}).pop(d, None)
            return ok

        lo, hi = 100 * TIME_EPS, self.settle
        if not works(lo):
            return None
        while hi - lo > 1e-3 * hi:
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if works(mid) else (lo, mid)
        return lo

    def _owe(self, cols: IntArray) -> None:
        """A move onto the candidates ``cols`` fell due: work on those columns from now on."""
        if self._d_e is not None:  # the columns worked on, as after the move
            self._d_cols = cols
            self._d_stacks = {}
            self._worked = None

    def _moved(self, sub: CandidateTable, cols: IntArray) -> None:
        """The state moved onto ``sub``, the table of the candidates ``cols``: cut to those columns."""
        self._waiters = None  # read from the stacks of the table moved onto, when next asked
        if self._d_e is not None and self._d_lt is not None:
            self._d_e, self._d_lt = _cut(self._d_e, cols), _cut(self._d_lt, cols)
            assert self._d_cols is not None  # a subset of ``cols`` (``_owe``, then ``_d_update``)
            self._d_cols = np.searchsorted(cols, self._d_cols)
        if self._graph is not None:  # the same graph, read on the kept columns
            graph, ks = self._graph
            self._graph = (graph, cols if ks is None else ks[cols])
        self._d_doomed = self._d_plain = self._d_in = self._crossed = None
        self._d_stacks = {}
        self._spare = None  # the other table's columns (a move before the epoch)
        self._worked = None
