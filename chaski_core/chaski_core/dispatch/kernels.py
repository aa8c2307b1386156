"""The compiled inner loops of the dispatcher, each the twin of a numpy reference kept in the room
that uses it (the reference is the specification; the loop takes its steps in its order with the
same IEEE operations, so the two agree bit for bit, as the tests check):

- ``free_ranges`` (``_ranges_k``): the candidate masks of trie ranges, ``CandidateTable.expand``
  and ``free_of`` in one pass (reference: their numpy passes, in ``table``);
- ``refold_slots`` (``_refold_k``): a fold of an event's record slots folded again on the ranges
  written alone (reference: ``slots.SlotBounds.fold``);
- ``path_sweeps`` (``_sweeps``): the shortest paths to and from one event over every candidate's
  D-tightened network, a block of columns at a time (reference: ``paths._distances_numpy``);
- ``relax_sweeps`` (``_relax_sweeps``): the propagation of the D-aware bounds (reference:
  ``settle.SettleWindows._d_relax_numpy``);
- ``gather_columns`` (``_gather_k``): the D-aware bounds of some columns gathered into buffers
  (reference: ``settle.SettleWindows._gather_numpy``, a ``np.take`` per row, which given ``out`` copies
  each row through a buffer of its own: four times the compiled loop's time on the two-arm plan);
- ``tighten_row`` (``_tighten_k``): one row of the D-aware bounds tightened by an event's window on
  the columns worked on, read from its folded slots and tested in the one pass (reference:
  ``settle.SettleWindows._tighten_numpy``, the window read, tested and applied by numpy passes).

It owns the loops and the choice between numba and the numpy fallback, nothing else: each loop is
compiled for its one signature when this module is imported (from numba's cache on disk after the
first time; ``make install`` pays the compilation), with no fast-math, so a call with other types
is refused rather than compiled anew and no call pays for a compilation. Each handle is None where
numba is missing (pinned in requirements.txt, but an image may lack it): the rooms then run their
numpy references, the same values, slower. The rooms read a handle at call time
(``kernels.relax_sweeps``), so a test can turn one off.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from .common import BoolArray, FloatArray, IntArray

__all__ = ["free_ranges", "gather_columns", "path_sweeps", "refold_slots", "relax_sweeps", "tighten_row"]


def _ranges_k(
    lo: IntArray, hi: IntArray, nodes: IntArray, prev: IntArray, waits: BoolArray, out: BoolArray
) -> None:  # pragma: no cover - runs compiled
    """Per candidate, whether it is below none of the trie ``nodes`` (the running count of their
    ranges [lo, hi) begun and not ended is not > 0: the integer sums of ``CandidateTable.expand``)
    and, where ``prev`` is given, its ``prev`` is none of those flagged in ``waits`` (by
    ``prev + 1``). Its negation is ``expand``: one pass over the candidates,
    not the numpy passes' two counts, a running sum and a comparison."""
    k = out.size
    diff = np.zeros(k + 1, dtype=np.int64)
    for j in nodes:
        diff[lo[j]] += 1
        diff[hi[j]] -= 1
    acc = 0
    check = prev.size > 0
    for i in range(k):
        acc += diff[i]
        free = acc <= 0
        if free and check:
            free = not waits[prev[i] + 1]
        out[i] = free


def _refold_k(
    flat: FloatArray, a: int, up: IntArray, starts: IntArray, stops: IntArray, lower: bool, vals: FloatArray
) -> None:  # pragma: no cover - runs compiled
    """``slots.SlotBounds.fold`` into ``vals`` (the slots in their own order, parents first) on the ranges
    [starts[r], stops[r]) alone: each slot ``fold``'s tightening of its own value by its folded
    parent ``up`` (-1: none), numpy's ``maximum`` / ``minimum`` exactly (on a tie of 0.0 and -0.0 the
    second operand, a NaN from either). A range is a slot's whole subtree, so a slot is folded
    after its parent wherever both are; the slots outside every range keep their values."""
    for r in range(starts.size):
        for j in range(starts[r], stops[r]):
            x = flat[a + j]
            p = up[j]
            if p >= 0:
                y = vals[p]
                if lower:  # noqa: SIM108 - a branch per bound kind reads plainer than nested ternaries
                    x = x if (x > y or math.isnan(x)) else y
                else:
                    x = x if (x < y or math.isnan(x)) else y
            vals[j] = x


def _sweeps(
    x: int,
    order: IntArray,
    pending: BoolArray,
    ys: IntArray,
    start: IntArray,
    w: FloatArray,
    cols: IntArray,
    eps: float,
    block: int,
    to: FloatArray,
    fr: FloatArray,
) -> None:  # pragma: no cover - runs compiled (``path_sweeps``)
    """``paths.distances`` into ``to`` and ``fr`` ([event, column]), ``block`` columns at a time: on those
    columns, the sweeps of ``paths._distances_numpy`` with the same operations in the same order (a sum
    from x outwards, a lowering by more than ``eps``, a minimum over z's rows in order); an event is
    relaxed where any of the block's columns asks for it, which leaves the others as they are."""
    n = pending.size
    m = ys.size
    rounds = order.size + 1
    # the pending events with an edge into each event (``into`` of the numpy sweeps), as CSR
    first = np.zeros(n + 1, dtype=np.int64)
    for a in order:
        for r in range(start[a], start[a + 1]):
            first[ys[r] + 1] += 1
    for i in range(n):
        first[i + 1] += first[i]
    pred = np.empty(first[n], dtype=np.int64)
    fill = first[:n].copy()
    for a in order:
        for r in range(start[a], start[a + 1]):
            y = ys[r]
            pred[fill[y]] = a
            fill[y] += 1
    wb = np.empty((m, block))  # the block's weights, gathered
    cb = np.empty((n, block))  # the block's distances
    via = np.empty(block)
    flag = np.zeros(n, dtype=np.bool_)
    for c0 in range(0, cols.size, block):
        b = min(block, cols.size - c0)
        for a in order:
            for r in range(start[a], start[a + 1]):
                if pending[ys[r]]:
                    for j in range(b):
                        wb[r, j] = w[r, cols[c0 + j]]
        # from x: an event pushes where its entry was lowered since it last pushed
        cb[:, :b] = np.inf
        cb[x, :b] = 0.0
        flag[:] = False
        flag[x] = True
        live = 1
        sweeps = 0
        while live and sweeps < rounds:
            sweeps += 1
            for a in order:
                if not flag[a]:
                    continue
                flag[a] = False
                live -= 1
                for r in range(start[a], start[a + 1]):
                    y = ys[r]
                    if not pending[y]:
                        continue
                    hit = False
                    for j in range(b):
                        cand = cb[a, j] + wb[r, j]
                        old = cb[y, j]
                        lower = cand < old - eps
                        cb[y, j] = cand if lower else old
                        hit |= lower
                    if hit and not flag[y]:
                        flag[y] = True
                        live += 1
        fr[:, c0 : c0 + b] = cb[:, :b]
        # to x: an event pulls where a neighbour's entry was lowered since it last pulled
        cb[:, :b] = np.inf
        cb[x, :b] = 0.0
        flag[:] = False
        live = 0
        for i in range(first[x], first[x + 1]):
            if not flag[pred[i]]:
                flag[pred[i]] = True
                live += 1
        sweeps = 0
        while live and sweeps < rounds:
            sweeps += 1
            for z in order:
                if not flag[z]:
                    continue
                flag[z] = False
                live -= 1
                seen = False
                for r in range(start[z], start[z + 1]):
                    y = ys[r]
                    if not pending[y]:
                        continue
                    if not seen:
                        for j in range(b):
                            via[j] = wb[r, j] + cb[y, j]
                        seen = True
                        continue
                    for j in range(b):
                        v = wb[r, j] + cb[y, j]
                        u = via[j]
                        via[j] = u if u <= v or math.isnan(u) else v  # np.minimum: the first NaN, else the least
                if not seen:
                    continue
                hit = False
                for j in range(b):
                    old = cb[z, j]
                    lower = via[j] < old - eps
                    cb[z, j] = via[j] if lower else old
                    hit |= lower
                if hit:
                    for i in range(first[z], first[z + 1]):
                        if not flag[pred[i]]:
                            flag[pred[i]] = True
                            live += 1
        to[:, c0 : c0 + b] = cb[:, :b]


def _cut_rows(
    w: FloatArray, wcols: IntArray, wk: FloatArray, cut: BoolArray, s0: int, s1: int, m: int
) -> None:  # pragma: no cover - runs compiled
    """The rows [s0, s1) of one stack's weights ``w`` cut to the columns ``wcols`` (the first ``m``)
    into ``wk``, each row once per set of columns (``cut`` marks the rows done): what
    ``_relax_sweeps`` does before it reads a stack, in each of its three steps."""
    for r in range(s0, s1):
        if not cut[r]:
            for j in range(m):
                wk[r, j] = w[r, wcols[j]]
            cut[r] = True


def _relax_sweeps(
    e0: FloatArray,
    lt0: FloatArray,
    ys: IntArray,
    start: IntArray,
    w: FloatArray,
    wcols0: IntArray,
    first: IntArray,
    pred: IntArray,
    pending: BoolArray,
    down: BoolArray,
    up: BoolArray,
    eps: float,
    stack_width: int,
    freeze_round: int,
    freeze_min: int,
    floors0: FloatArray,
    wk0: FloatArray,
    cut0: BoolArray,
    rose: BoolArray,
    fell: BoolArray,
    has: BoolArray,
    seen: IntArray,
    raised: IntArray,
    ctl: IntArray,
    budget: int,
    spare: FloatArray,
    spare_w: FloatArray,
    spare_i: IntArray,
    spare_cut: BoolArray,
    carry: BoolArray,
) -> None:  # pragma: no cover - runs compiled (``relax_sweeps``)
    """``settle.SettleWindows._d_relax_numpy`` on ``e``, ``lt`` ([event, column]; column j reads the weights of column
    ``wcols[j]`` of ``w``), in place: the same steps in the same order, each with the same IEEE
    operations entry for entry (a cap ``lt[a] + w``, kept where it is below the latest time by
    more than ``eps`` in some column, as ``np.minimum``; a floor ``e[y] - w`` maximized row after
    row, or over the rows raised since it was last taken, as ``np.maximum`` and its reduction;
    ``np.minimum``/``np.maximum`` give their first operand only when strictly less/greater or NaN,
    else the second: written as the second unless the first is strictly on its side or the second
    alone is NaN, a form the compiler keeps branch-free, twice as fast). ``down``/``up``: the events to propagate latest/earliest times from (taken
    over); ``floors``: [event, column] scratch; ``rose``/``fell`` get the events moved. After
    ``freeze_round`` rounds it looks, as ``SettleWindows._unsettled``, for the columns some step would still
    change a bit of, and goes on over those alone (copied out, then back) if at most half are left,
    on ``freeze_min`` columns at the least: so its steps take the numpy steps' widths too.

    It stops once it has gone through ``budget`` entries (a stack's rows times the columns, for each
    stack it reads; at least one stack per call), at the next stack, even inside a round's pass,
    and can be called again to go on: what it keeps between calls is in ``has``, ``seen``,
    ``raised`` (zeros, zeros and -1 at first), ``down``, ``up``, ``carry`` (the events the pass
    under way moved and those the earliest times' pass reads: 2n, False at first) and ``ctl``
    (rounds left, rounds done, steps, frozen, columns frozen to, over, begun, the pass under way:
    0 between rounds, 1 latest times, 2 earliest times, and the event it goes on from: zeros at
    first), the columns it goes on over alone in the spare buffers (``spare``: their earliest and
    latest times and floors, ``spare_w`` their weights, ``spare_i`` their weights' columns and
    themselves, ``spare_cut``; room for half the columns). ``ctl[5]`` is 1 once it is over, the
    unsettled columns copied back: the same steps in the same order, so the same bits as one call
    with no budget. (The look for settled columns at ``freeze_round`` is not cut: one pass over the
    stepping events' stacks at most, counted against the budget as two.)"""
    n, m0 = e0.shape
    rows = w.shape[0]
    if ctl[6] == 0:  # begun now
        ctl[6] = 1
        ctl[0] = 1
        for x in range(n):
            ctl[0] += 1 if pending[x] else 0
    rounds, done_rounds, step, frozen = ctl[0], ctl[1], ctl[2], ctl[3] == 1
    if frozen:
        count = ctl[4]
        e = spare[: n * count].reshape((n, count))
        lt = spare[n * count : 2 * n * count].reshape((n, count))
        floors = spare[2 * n * count : 3 * n * count].reshape((n, count))
        wk = spare_w[: rows * count].reshape((rows, count))
        wcols, live_cols, cut = spare_i[:count], spare_i[m0 : m0 + count], spare_cut
        m = count
    else:
        e, lt, wcols, floors, wk, cut = e0, lt0, wcols0, floors0, wk0, cut0
        live_cols = spare_i[m0:m0]
        m = m0
    top = np.empty(m0)
    nxt = carry[:n]  # the events moved in the pass under way (kept between calls: it may stop inside one)
    want = carry[n:]  # the events the earliest times' pass looks at
    phase, pos = ctl[7], ctl[8]
    live = 0
    for x in range(n):
        live += 1 if down[x] or up[x] else 0
    work = 0
    while True:
        if phase == 0:  # a round begins
            if not live or rounds <= 0 or work >= budget:
                break
            rounds -= 1
            done_rounds += 1
            if done_rounds == freeze_round and not frozen and m >= 2 * freeze_min:
                # which columns a step would still change a bit of: a cap of a pending event's latest
                # times, or its earliest times raised to its whole stack's floor now or to the one kept
                # (the stepping events first, likeliest to move; no further past half the columns,
                # as it would not go on over those alone then)
                moves = np.zeros(m, dtype=np.bool_)
                count = 0
                for k in range(2 * n):
                    a = k % n
                    if (k < n) != (down[a] or up[a]) or not pending[a] or start[a] == start[a + 1]:
                        continue
                    if count > m // 2:
                        break
                    s0, s1 = start[a], start[a + 1]
                    work += 2 * (s1 - s0) * m
                    _cut_rows(w, wcols, wk, cut, s0, s1, m)  # the stack's weights cut to the columns, once per columns
                    for r in range(s0, s1):
                        y = ys[r]
                        if not pending[y]:
                            continue
                        for j in range(m):
                            cap = lt[a, j] + wk[r, j]
                            now = lt[y, j]
                            v = now if now < cap or math.isnan(now) else cap
                            if not math.isnan(now) and (
                                v != now or (v == 0.0 and math.copysign(1.0, v) != math.copysign(1.0, now))
                            ):
                                count += 0 if moves[j] else 1
                                moves[j] = True
                    for j in range(m):
                        top[j] = e[ys[s0], j] - wk[s0, j]
                    for r in range(s0 + 1, s1):
                        y = ys[r]
                        for j in range(m):
                            v = e[y, j] - wk[r, j]
                            acc = top[j]
                            top[j] = v if acc <= v or (v != v and acc == acc) else acc  # noqa: PLR0124 - x != x: the NaN test kept branch-free (math.isnan is not)
                    for j in range(m):
                        now = e[a, j]
                        if math.isnan(now):
                            continue
                        v = now if now > top[j] else top[j]
                        if v != now or (v == 0.0 and math.copysign(1.0, v) != math.copysign(1.0, now)):
                            count += 0 if moves[j] else 1
                            moves[j] = True
                        if has[a]:
                            v = now if now > floors[a, j] else floors[a, j]
                            if v != now or (v == 0.0 and math.copysign(1.0, v) != math.copysign(1.0, now)):
                                count += 0 if moves[j] else 1
                                moves[j] = True
                if count <= m // 2:
                    # the others are settled: no step changes a bit of them, nor can they open one
                    live_cols = spare_i[m0 : m0 + count]
                    live_cols[:] = np.flatnonzero(moves)
                    e2 = spare[: n * count].reshape((n, count))
                    lt2 = spare[n * count : 2 * n * count].reshape((n, count))
                    fl2 = spare[2 * n * count : 3 * n * count].reshape((n, count))
                    wc2 = spare_i[:count]
                    for i in range(count):
                        c = live_cols[i]
                        wc2[i] = wcols[c]
                        for x in range(n):
                            e2[x, i] = e[x, c]
                            lt2[x, i] = lt[x, c]
                            fl2[x, i] = floors[x, c] if has[x] else 0.0
                    e, lt, floors, wcols = e2, lt2, fl2, wc2
                    wk = spare_w[: rows * count].reshape((rows, count))
                    cut = spare_cut
                    cut[:] = False
                    m = count
                    frozen = True
                    ctl[4] = count
            nxt[:] = False
            phase, pos = 1, 0
        if phase == 1:
            # latest times: each pending a in order caps its stack's pending rows (hit in some column)
            stop = n
            for a in range(pos, n):
                if work >= budget:
                    stop = a
                    break
                if not down[a] or not pending[a]:
                    continue
                s0, s1 = start[a], start[a + 1]
                work += (s1 - s0) * m
                _cut_rows(w, wcols, wk, cut, s0, s1, m)  # the stack's weights cut to the columns, once per columns
                for r in range(s0, s1):
                    y = ys[r]
                    if not pending[y]:
                        continue
                    hit = False
                    for j in range(m):
                        if lt[a, j] + wk[r, j] < lt[y, j] - eps:
                            hit = True
                            break
                    if not hit:
                        continue
                    for j in range(m):
                        cap = lt[a, j] + wk[r, j]
                        now = lt[y, j]
                        lt[y, j] = cap if now >= cap or (cap != cap and now == now) else now  # noqa: PLR0124 - x != x: the NaN test kept branch-free (math.isnan is not)
                    nxt[y] = True
                    fell[y] = True
            if stop < n:
                pos = stop
                break  # the budget spent inside the pass: called again, it goes on from a
            down[:] = nxt
            # earliest times: each pending event waiting on one raised, in order, takes its stack's floor
            want[:] = False
            for a in range(n):
                if up[a]:
                    for i in range(first[a], first[a + 1]):
                        if pending[pred[i]]:
                            want[pred[i]] = True
            nxt[:] = False
            phase, pos = 2, 0
        stop = n
        for z in range(pos, n):
            if work >= budget:
                stop = z
                break
            if not want[z]:
                continue
            s0, s1 = start[z], start[z + 1]
            work += (s1 - s0) * m
            _cut_rows(w, wcols, wk, cut, s0, s1, m)  # the stack's weights cut to the columns, once per columns
            if not has[z]:
                for j in range(m):
                    floors[z, j] = e[ys[s0], j] - wk[s0, j]
                for r in range(s0 + 1, s1):
                    y = ys[r]
                    for j in range(m):
                        v = e[y, j] - wk[r, j]
                        acc = floors[z, j]
                        floors[z, j] = v if acc <= v or (v != v and acc == acc) else acc  # noqa: PLR0124 - x != x: the NaN test kept branch-free (math.isnan is not)
            else:
                count = 0
                for r in range(s0, s1):
                    count += 1 if raised[ys[r]] > seen[z] else 0
                if not count:
                    continue  # the same floor, which z's earliest times already hold
                if m < stack_width and count > 2:  # reduced over the rows, then into the floor
                    begun = False
                    for r in range(s0, s1):
                        y = ys[r]
                        if raised[y] <= seen[z]:
                            continue
                        if not begun:
                            for j in range(m):
                                top[j] = e[y, j] - wk[r, j]
                            begun = True
                            continue
                        for j in range(m):
                            v = e[y, j] - wk[r, j]
                            acc = top[j]
                            top[j] = v if acc <= v or (v != v and acc == acc) else acc  # noqa: PLR0124 - x != x: the NaN test kept branch-free (math.isnan is not)
                    for j in range(m):
                        acc = floors[z, j]
                        v = top[j]
                        floors[z, j] = v if acc <= v or (v != v and acc == acc) else acc  # noqa: PLR0124 - x != x: the NaN test kept branch-free (math.isnan is not)
                else:  # row after row into the floor
                    for r in range(s0, s1):
                        y = ys[r]
                        if raised[y] <= seen[z]:
                            continue
                        for j in range(m):
                            v = e[y, j] - wk[r, j]
                            acc = floors[z, j]
                            floors[z, j] = v if acc <= v or (v != v and acc == acc) else acc  # noqa: PLR0124 - x != x: the NaN test kept branch-free (math.isnan is not)
            step += 1
            has[z] = True
            seen[z] = step
            hit = False
            for j in range(m):
                if floors[z, j] > e[z, j] + eps:
                    hit = True
                    break
            if hit:
                for j in range(m):
                    now = e[z, j]
                    v = floors[z, j]
                    e[z, j] = v if now <= v or (v != v and now == now) else now  # noqa: PLR0124 - x != x: the NaN test kept branch-free (math.isnan is not)
                raised[z] = step
                nxt[z] = True
                rose[z] = True
        if stop < n:
            pos = stop
            break  # the budget spent inside the pass: called again, it goes on from z
        up[:] = nxt
        live = 0
        for x in range(n):
            live += 1 if down[x] or up[x] else 0
        phase, pos = 0, 0
    ctl[0], ctl[1], ctl[2], ctl[3] = rounds, done_rounds, step, 1 if frozen else 0
    ctl[7], ctl[8] = phase, pos
    if phase != 0 or (live and rounds > 0):
        return  # the budget spent: called again, it goes on
    ctl[5] = 1
    if frozen:  # the unsettled columns back
        for i in range(live_cols.size):
            c = live_cols[i]
            for x in range(n):
                e0[x, c] = e[x, i]
                lt0[x, c] = lt[x, i]


def _gather_k(e: FloatArray, lt: FloatArray, cols: IntArray, e_c: FloatArray, lt_c: FloatArray) -> None:  # pragma: no cover
    """``e[:, cols]`` into ``e_c`` and ``lt[:, cols]`` into ``lt_c`` (row-major [event, column], the
    first ``cols.size`` columns of each), a row at a time: copies, no arithmetic."""
    m = cols.size
    for x in range(e.shape[0]):
        src_e, src_lt, out_e, out_lt = e[x], lt[x], e_c[x], lt_c[x]
        for c in range(m):
            j = cols[c]
            out_e[c] = src_e[j]
            out_lt[c] = src_lt[j]


def _tighten_k(
    src: FloatArray,
    reads: npt.NDArray[np.int32],
    cols: IntArray,
    s: float,
    with_s: bool,
    row: FloatArray,
    eps: float,
    lower: bool,
) -> bool:  # pragma: no cover - runs compiled
    """Per column c, the window's bound ``v = src[reads[cols[c]]]`` (``reads`` empty: ``src[cols[c]]``; a
    negative read counts from the end, the "none" value, as numpy's index does), with ``with_s``
    tightened by the S bound ``s`` as ``np.maximum(s, v)`` (lower) / ``np.minimum(s, v)`` (upper); and
    whether it is past ``row[c]`` by more than ``eps`` in some column (``v > row[c] + eps`` /
    ``v < row[c] - eps``). If so, ``row`` is tightened in place as ``np.maximum(row, v)`` /
    ``np.minimum(row, v)`` and True is returned; else ``row`` is left as it is. numpy's choice
    throughout: the first operand only when strictly greater / less, or NaN. Each step is a loop
    of its own with no branch on the data (a select), which is what makes it faster than numpy's
    passes: the reads and comparisons of an upper and a lower bound are data-dependent coin flips."""
    m = cols.size
    size = src.size
    v = np.empty(m)
    if reads.size > 0:
        for c in range(m):
            j = reads[cols[c]]
            v[c] = src[j + size if j < 0 else j]
    else:
        for c in range(m):
            v[c] = src[cols[c]]
    if with_s:
        if math.isnan(s):
            v[:] = s
        elif lower:
            for c in range(m):
                v[c] = s if s > v[c] else v[c]
        else:
            for c in range(m):
                v[c] = s if s < v[c] else v[c]
    past = False
    if lower:
        for c in range(m):
            past |= v[c] > row[c] + eps
    else:
        for c in range(m):
            past |= v[c] < row[c] - eps
    if not past:
        return False
    for c in range(m):
        r = row[c]
        if lower:
            row[c] = r if (r > v[c] or math.isnan(r)) else v[c]
        else:
            row[c] = r if (r < v[c] or math.isnan(r)) else v[c]
    return True


free_ranges: Callable[..., None] | None = None
gather_columns: Callable[..., None] | None = None
tighten_row: Callable[..., bool] | None = None
refold_slots: Callable[..., None] | None = None
path_sweeps: Callable[..., None] | None = None
relax_sweeps: Callable[..., None] | None = None
try:
    from numba import njit, types
except ImportError:  # pragma: no cover - the test environment has numba
    pass
else:
    _i64, _f64, _b1 = types.int64, types.float64, types.boolean
    free_ranges = njit(types.void(_i64[::1], _i64[::1], _i64[::1], _i64[::1], _b1[::1], _b1[::1]), cache=True, nogil=True)(
        _ranges_k
    )
    refold_slots = njit(types.void(_f64[::1], _i64, _i64[::1], _i64[::1], _i64[::1], _b1, _f64[::1]), cache=True, nogil=True)(
        _refold_k
    )
    gather_columns = njit(types.void(_f64[:, ::1], _f64[:, ::1], _i64[::1], _f64[:, ::1], _f64[:, ::1]), cache=True, nogil=True)(
        _gather_k
    )
    tighten_row = njit(
        types.boolean(_f64[::1], types.int32[::1], _i64[::1], _f64, _b1, _f64[::1], _f64, _b1), cache=True, nogil=True
    )(_tighten_k)
    path_sweeps = njit(
        types.void(
            _i64, _i64[::1], _b1[::1], _i64[::1], _i64[::1], _f64[:, ::1], _i64[::1], _f64, _i64, _f64[:, ::1], _f64[:, ::1]
        ),
        cache=True,
        nogil=True,
    )(_sweeps)
    # the helper is inlined where ``_relax_sweeps`` calls it (a compiled function, as the loop's
    # global, when that is compiled): the same loop three times over, written once
    _cut_rows = njit(inline="always", nogil=True)(_cut_rows)
    relax_sweeps = njit(
        types.void(
            _f64[:, ::1],
            _f64[:, ::1],
            _i64[::1],
            _i64[::1],
            _f64[:, ::1],
            _i64[::1],
            _i64[::1],
            _i64[::1],
            _b1[::1],
            _b1[::1],
            _b1[::1],
            _f64,
            _i64,
            _i64,
            _i64,
            _f64[:, ::1],
            _f64[:, ::1],
            _b1[::1],
            _b1[::1],
            _b1[::1],
            _b1[::1],
            _i64[::1],
            _i64[::1],
            _i64[::1],
            _i64,
            _f64[::1],
            _f64[::1],
            _i64[::1],
            _b1[::1],
            _b1[::1],
        ),
        cache=True,
        nogil=True,
    )(_relax_sweeps)
