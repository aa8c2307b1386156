"""Shortest paths to and from one event over every candidate's D-tightened network at once, column by column.

The kernel behind the promises' distances (``RobotPromises._dist``): Bellman-Ford in sweeps over
the pending events in a fixed order, both ways, on a [event, candidate] array, a block of columns
at a time (``distances``, compiled with numba: a promise asks for hundreds of columns over a few
hundred edges, which as numpy calls cost more in their overhead than in their arithmetic; no
fast-math, so each column gets the very IEEE operations written, in their order). An entry is
lowered only by more than the time tolerance, and an event is relaxed again only where one of its
entries (pushing) or of its neighbours' (pulling) was lowered since it last was: relaxing it where
nothing changed leaves every entry as it is. So each candidate's column is computed from that column
alone, whatever other columns are computed with it: distances computed once for many candidates
may be cut to any of them (``DistCache``), and agree with a computation over those candidates
alone, bit for bit. The same sweeps over all columns at once, as numpy arrays (``_distances_numpy``,
the former kernel, kept as the tests' reference), give the same values: a column none of whose
entries changed is left as it is by the sweep that relaxes the others.

The claim edges are read from one materialized graph (``Edges``: every event's neighbours and the
weights to them over every candidate), built from the claim stacks once per table and settle
interval: ``Edges.of`` gives the graph it built before for the very same stacks (the table's cached
arrays), so the promises' distances and the settle windows' propagation (``settle.ClaimGraph``),
which both ask for it, read one graph, not a copy each; and the table holds its stacks as the
rows of the graph's very arrays (``ClaimStacks``, ``is_rows``), so the weights are held
once in all. The sweeps run compiled (``kernels.path_sweeps``, compiled for one signature when that module is imported); without numba
(pinned in requirements.txt, but an image may lack it) the numpy sweeps serve: the same values,
slower.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from . import kernels
from .common import TIME_EPS, BoolArray, FloatArray, IntArray

__all__ = ["Stack", "Edges", "is_rows", "ClaimStacks", "distances", "Dist", "DistCache"]

#: up to this many entries an event's rows are relaxed at once, as one array (small: in cache);
#: beyond, a row at a time through one row of scratch (``_distances_numpy``)
_STACKED = 1 << 16

#: columns computed together by the kernel (``kernels.path_sweeps``)
_BLOCK = 256

#: an event's claim edges: its neighbours and the weights [neighbour, column] to them
Stack = Callable[[int], tuple[IntArray, FloatArray]]


@dataclass(frozen=True)
class Edges:
    """Every event's claim edges in one graph: the neighbours of z are ``ys[start[z]:start[z + 1]]``
    (each once), ``w`` the weights [edge, candidate] of those edges over every candidate."""

    ys: IntArray
    start: IntArray
    w: FloatArray

    @classmethod
    def of(cls, n: int, k: int, stack: Stack) -> Edges:
        """The graph of the stacks ``stack(z)`` of the ``n`` events, over ``k`` candidates (one copy of
        them): the one built before from the very same arrays while it is in use (``_BUILT``), so the
        parts that ask for the claim graph of one table and D share it. The stacks are never written
        (they are the table's cache), so the same arrays give the same graph, bit for bit. Stacks
        that are the consecutive rows of one pair of arrays (the table's cache lays them out so once
        it holds every event's, ``ClaimStacks``) are not copied: the graph is those arrays."""
        for z in range(n):
            stack(z)  # every stack made first: their holder may lay them out anew once it holds all
        stacks = [stack(z) for z in range(n)]  # then taken as held
        arrays = [a for pair in stacks for a in pair]
        key = (n, k, *map(id, arrays))
        hit = _BUILT.get(key)
        if hit is not None:
            made = hit[1]()
            if made is not None and all(ref() is a for ref, a in zip(hit[0], arrays, strict=True)):
                return made
        made = cls._build(n, k, stacks)
        _BUILT[key] = (tuple(map(weakref.ref, arrays)), weakref.ref(made, lambda ref: _forget(key, ref)))
        return made

    @classmethod
    def _build(cls, n: int, k: int, stacks: Sequence[tuple[IntArray, FloatArray]]) -> Edges:
        start = np.zeros(n + 1, dtype=np.int64)
        np.cumsum([ys.size for ys, _ in stacks], out=start[1:])
        if not int(start[-1]):
            return cls(np.zeros(0, dtype=np.int64), start, np.zeros((0, k)))
        whole = _rows_of_one(stacks, start, k)
        if whole is not None:
            return cls(whole[0], start, whole[1])
        ys = np.ascontiguousarray(np.concatenate([ys for ys, _ in stacks]), dtype=np.int64)
        w = np.ascontiguousarray(np.concatenate([w for _, w in stacks]), dtype=np.float64)
        return cls(ys, start, w)


def _rows_of_one(stacks: Sequence[tuple[IntArray, FloatArray]], start: IntArray, k: int) -> tuple[IntArray, FloatArray] | None:
    """The pair of arrays whose consecutive rows the ``stacks`` are, event after event (``start``),
    as ``Edges`` lays them out (contiguous, int64 and float64, every row a stack's), if they are."""
    ys, w = stacks[0][0].base, stacks[0][1].base
    if not (
        isinstance(ys, np.ndarray)
        and isinstance(w, np.ndarray)
        and ys.dtype == np.int64
        and w.dtype == np.float64
        and ys.shape == (int(start[-1]),)
        and w.shape == (int(start[-1]), k)
        and ys.flags.c_contiguous
        and w.flags.c_contiguous
    ):
        return None
    spans = zip(start[:-1].tolist(), start[1:].tolist(), strict=True)
    return (ys, w) if all(is_rows(stack, ys, w, a, b) for stack, (a, b) in zip(stacks, spans, strict=True)) else None


def is_rows(stack: tuple[IntArray, FloatArray], ys: IntArray, w: FloatArray, a: int, b: int) -> bool:
    """Whether ``stack`` is the rows [a, b) of the arrays ``ys`` and ``w`` themselves (views of their
    memory, as ``Edges`` lays a stack out), not a copy of them."""
    ys_z, w_z = stack
    if ys_z.base is not ys or w_z.base is not w or ys_z.shape != (b - a,) or w_z.shape != (b - a, *w.shape[1:]):
        return False
    if a == b:
        return True  # an empty slice holds no memory (numpy gives it the start of its base's)
    return bool(
        ys_z.__array_interface__["data"][0] == ys.__array_interface__["data"][0] + a * ys.strides[0]
        and w_z.__array_interface__["data"][0] == w.__array_interface__["data"][0] + a * w.strides[0]
    )


#: the graphs ``Edges.of`` built, by the identities of the stack arrays they were built from: those
#: arrays and the graph held weakly (the parts that read the graph hold it), so an entry keeps
#: nothing alive and goes with its graph; a hit checks the arrays are the very ones (ids are reused)
_BUILT: dict[tuple[int, ...], tuple[tuple[weakref.ref[np.ndarray], ...], weakref.ref[Edges]]] = {}


def _forget(key: tuple[int, ...], ref: weakref.ref[Edges]) -> None:
    """A graph ``Edges.of`` built is gone: its entry too, unless another took its key meanwhile."""
    hit = _BUILT.get(key)
    if hit is not None and hit[1] is ref:
        del _BUILT[key]


def distances(x: int, pending: BoolArray, cols: IntArray, edges: Edges) -> tuple[FloatArray, FloatArray]:
    """Per [event, column], the shortest path to ``x`` and from ``x`` over the pending events, in the
    candidates ``cols`` of ``edges`` (column c is candidate ``cols[c]``).

    A path's length is summed from ``x`` outwards both ways (from x: x's edge first; to x: x's
    edge last), and at most one sweep per pending event is made (Bellman-Ford's bound: a column
    with a negative cycle stops there). The same values as ``_distances_numpy`` over the stacks of
    the pending neighbours cut to ``cols``, bit for bit.
    """
    n = pending.size
    if not 0 <= x < n or edges.start.size != n + 1 or (cols.size and not 0 <= cols.min() <= cols.max() < edges.w.shape[1]):
        raise ValueError(
            f"distances: event {x} of {n}, or columns {cols} outside a graph of {edges.w.shape[1]}"
        )  # unchecked in the kernel
    pending = np.ascontiguousarray(pending, dtype=np.bool_)
    cols = np.ascontiguousarray(cols, dtype=np.int64)
    sweeps = kernels.path_sweeps
    if sweeps is None:
        return _distances_numpy(x, n, cols.size, pending, *_stacks(edges, pending, cols))
    order = np.flatnonzero(pending).astype(np.int64, copy=False)
    to = np.empty((n, cols.size))
    fr = np.empty((n, cols.size))
    sweeps(int(x), order, pending, edges.ys, edges.start, edges.w, cols, float(TIME_EPS), _BLOCK, to, fr)
    return to, fr


def _stacks(edges: Edges, pending: BoolArray, cols: IntArray) -> tuple[Stack, list[set[int]]]:
    """The arguments of ``_distances_numpy`` from ``edges``: each event's stack cut to its pending
    neighbours and the columns ``cols``, and every event's predecessors."""
    n = edges.start.size - 1
    into: list[set[int]] = [set() for _ in range(n)]
    spans = [(int(a), int(b)) for a, b in zip(edges.start[:-1].tolist(), edges.start[1:].tolist(), strict=True)]
    for z, (a, b) in enumerate(spans):
        for y in edges.ys[a:b].tolist():
            into[y].add(z)

    def stack(z: int) -> tuple[IntArray, FloatArray]:
        a, b = spans[z]
        rows = a + np.flatnonzero(pending[edges.ys[a:b]])
        return edges.ys[rows], np.take(edges.w[rows], cols, axis=1)

    return stack, into


def _distances_numpy(
    x: int, n: int, width: int, pending: BoolArray, stack: Stack, into: Sequence[set[int]]
) -> tuple[FloatArray, FloatArray]:
    """``distances`` as numpy sweeps over all columns at once (the former kernel: the tests' reference).

    ``stack(z)`` gives z's edges z -> y to pending y, ``into[y]`` the events z with an edge z -> y.
    """
    order = np.flatnonzero(pending).tolist()
    rounds = len(order) + 1
    cand = np.empty(width)  # one row of scratch
    fr = np.full((n, width), np.inf)
    fr[x] = 0.0
    pushed = {x}  # events lowered somewhere since they last pushed
    sweeps = 0
    while pushed and sweeps < rounds:
        sweeps += 1
        for a in order:
            if a not in pushed:
                continue
            pushed.discard(a)
            ys, w = stack(a)
            if not ys.size:
                continue
            if ys.size * width <= _STACKED:
                # every neighbour at once (a is none of them, so its distance stays as it is
                # meanwhile: the same values as a row at a time); ys holds each neighbour once
                cands = fr[a] + w
                old = fr[ys]
                lower = cands < old - TIME_EPS
                hit = lower.any(axis=1)
                if hit.any():
                    fr[ys] = np.where(lower, cands, old)
                    pushed.update(ys[hit].tolist())
                continue
            # a row at a time through one row of scratch (a is none of its own neighbours, so its
            # distance stays as it is meanwhile: the same values as the rows stacked)
            for i, y in enumerate(ys.tolist()):
                np.add(fr[a], w[i], out=cand)
                lower = cand < fr[y] - TIME_EPS
                if lower.any():
                    np.copyto(fr[y], cand, where=lower)
                    pushed.add(y)
    to = np.full((n, width), np.inf)
    to[x] = 0.0
    pull = {z for z in into[x] if pending[z]}  # events with a neighbour lowered since they last pulled
    sweeps = 0
    while pull and sweeps < rounds:
        sweeps += 1
        for z in order:
            if z not in pull:
                continue
            pull.discard(z)
            ys, w = stack(z)
            if not ys.size:
                continue
            if ys.size * width <= _STACKED:
                via = np.minimum.reduce(w + to[ys], axis=0)  # the rows in order, as the loop below takes them
            else:
                via = np.add(w[0], to[ys[0]])
                for i, y in enumerate(ys.tolist()[1:], start=1):  # the rows in order, as the reduction takes them
                    np.add(w[i], to[y], out=cand)
                    np.minimum(via, cand, out=via)
            lower = via < to[z] - TIME_EPS
            if lower.any():
                np.copyto(to[z], via, where=lower)
                pull.update(y for y in into[z] if pending[y])
    return to, fr


class Dist:
    """Per [event, candidate] distances held on some columns only, +inf on the others; read by rows
    (``d[y]``, ``d[[y, z]]``: full rows, built on demand), so a promise keeps no [event, candidate]
    array of its own: the cache's columns are shared, not copied."""

    __slots__ = ("_rows", "cols", "data", "k")

    def __init__(self, cols: IntArray, data: FloatArray, k: int) -> None:
        self.cols, self.data, self.k = cols, data, k
        self._rows: dict[int, FloatArray] = {}  # full rows built so far (the data is never written)

    def __getitem__(self, rows: int | Sequence[int]) -> FloatArray:
        if isinstance(rows, int):
            hit = self._rows.get(rows)
            if hit is None:
                hit = self._rows[rows] = self._full(self.data[rows])
            return hit  # shared: the caller must not write into it
        return self._full(self.data[rows])

    def _full(self, sub: FloatArray) -> FloatArray:
        out: FloatArray = np.full((*sub.shape[:-1], self.k), np.inf)
        out[..., self.cols] = sub
        return out

    def least(self, rows: Sequence[int]) -> FloatArray:
        """``self[rows].min(axis=0)``, reduced over the columns held alone (the others are +inf in
        every row): the same values, in the same order of rows."""
        return self._full(self.data[list(rows)].min(axis=0))

    def below(self, rows: Sequence[int], bound: float) -> list[int]:
        """Those of ``rows`` with an entry below ``bound`` (read on the columns held: +inf elsewhere)."""
        if not rows or not self.cols.size:
            return []
        hit: list[bool] = np.asarray((self.data[list(rows)] < bound).any(axis=1)).tolist()
        return [y for y, h in zip(rows, hit, strict=True) if h]

    def cut(self, cols: IntArray) -> Dist:
        """The distances of the candidates ``cols`` (ascending) alone, numbered as in ``cols``."""
        at = np.searchsorted(cols, self.cols)
        on = at < cols.size
        on[on] = cols[at[on]] == self.cols[on]
        return Dist(at[on], self.data[:, on], cols.size)


class DistCache:
    """Distances computed per (settle interval, event, executed set), for the columns computed so far.

    Entries hold [event, column] arrays for a set of a table's columns; ``get`` answers for any
    subset of them (columns are independent, see ``distances``), ``put`` adds columns. The cache
    of a table cut to some candidates (``cut``) takes its origin's entries on first use, cut too.
    """

    def __init__(self, limit: int = 16) -> None:
        self.limit = limit
        self._entries: dict[tuple[float, int, bytes], tuple[BoolArray, FloatArray, FloatArray]] = {}
        self._origin: tuple[DistCache, IntArray] | None = None

    def _entry(self, key: tuple[float, int, bytes]) -> tuple[BoolArray, FloatArray, FloatArray] | None:
        hit = self._entries.get(key)
        if hit is None and self._origin is not None:
            parent, ks = self._origin
            up = parent._entry(key)
            if up is not None:
                have, to, fr = up
                on = have[ks]
                take = (np.cumsum(have) - 1)[ks[on]]
                hit = self._store(key, (on, to[:, take], fr[:, take]))
        return hit

    def _store(
        self, key: tuple[float, int, bytes], entry: tuple[BoolArray, FloatArray, FloatArray]
    ) -> tuple[BoolArray, FloatArray, FloatArray]:
        if key not in self._entries and len(self._entries) >= self.limit:
            self._entries.pop(next(iter(self._entries)))
        self._entries[key] = entry
        return entry

    def get(self, key: tuple[float, int, bytes], cols: IntArray) -> tuple[FloatArray, FloatArray] | None:
        """The distances of the columns ``cols`` (ascending), if all of them were computed (not copies:
        the caller must not write into them)."""
        hit = self._entry(key)
        if hit is None:
            return None
        have, to, fr = hit
        if not have[cols].all():
            return None
        if cols.size == to.shape[1]:
            return to, fr  # the very columns computed
        at = (np.cumsum(have) - 1)[cols]  # where a computed column sits in the entry's arrays
        return to[:, at], fr[:, at]

    def put(self, key: tuple[float, int, bytes], k: int, cols: IntArray, to: FloatArray, fr: FloatArray) -> None:
        """Add the distances of the columns ``cols`` (ascending) of a table of ``k`` candidates."""
        have = np.zeros(k, dtype=bool)
        have[cols] = True
        hit = self._entry(key)
        if hit is not None:
            old, to0, fr0 = hit
            both = have | old
            at = np.cumsum(both) - 1
            merged_to = np.empty((to.shape[0], int(both.sum())))
            merged_fr = np.empty_like(merged_to)
            merged_to[:, at[old]] = to0
            merged_fr[:, at[old]] = fr0
            merged_to[:, at[cols]] = to
            merged_fr[:, at[cols]] = fr
            have, to, fr = both, merged_to, merged_fr
        self._store(key, (have, to, fr))

    def cut(self, ks: IntArray) -> DistCache:
        """The cache of the table cut to the candidates ``ks`` (entries are cut when first asked for)."""
        out = DistCache(self.limit)
        out._origin = (self, ks)
        return out


class ClaimStacks(dict[tuple[float, int], tuple[IntArray, FloatArray]]):
    """The claim stacks per (D, event): an event's neighbours and the weights [neighbour, candidate]
    to them (``SettleWindows._claim_stack`` makes them, ``CandidateTable.cached`` cuts them).

    Once every event's stack under a D is held, they are laid out in one pair of arrays, event
    after event, each stack then held as a view of its rows (``_lay_out``): the layout of the
    claim graph (``paths.Edges``), which takes those very arrays (``Edges.of``), so the weights are
    held once for the stacks and the graph, not twice. A stack stored again (another array) is no
    view: the D is laid out anew. The stacks are never written, views or not. Every stack is made
    before the epoch (``Dispatcher.prepare``), and a move cuts a D laid out into one array alike
    (``CandidateTable.restrict_steps``), so no call after the epoch pays for a lay-out."""

    __slots__ = ("_count", "layouts", "n")

    def __init__(self, n: int) -> None:
        super().__init__()
        self.n = n
        self._count: dict[float, int] = {}
        #: per D laid out, the arrays its stacks are views of: neighbours, weights, and where each
        #: event's rows start (``paths.Edges``' ``ys``, ``w``, ``start``)
        self.layouts: dict[float, tuple[IntArray, FloatArray, IntArray]] = {}

    def __setitem__(self, key: tuple[float, int], value: tuple[IntArray, FloatArray]) -> None:
        d = key[0]
        if key not in self:
            self._count[d] = self._count.get(d, 0) + 1
        super().__setitem__(key, value)
        lay = self.layouts.get(d)
        if lay is not None and not is_rows(value, lay[0], lay[1], int(lay[2][key[1]]), int(lay[2][key[1] + 1])):
            del self.layouts[d]
        if d not in self.layouts and self._count[d] == self.n:
            self._lay_out(d)

    def adopt(self, d: float, layout: tuple[IntArray, FloatArray, IntArray]) -> None:
        """Hold every event's stack under ``d`` as the views of its rows of ``layout`` (no copy)."""
        ys, w, start = layout
        for z in range(self.n):
            a, b = int(start[z]), int(start[z + 1])
            if (d, z) not in self:
                self._count[d] = self._count.get(d, 0) + 1
            super().__setitem__((d, z), (ys[a:b], w[a:b]))
        self.layouts[d] = layout

    def _lay_out(self, d: float) -> None:
        stacks = [self[(d, z)] for z in range(self.n)]
        start = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum([ys.size for ys, _ in stacks], out=start[1:])
        k = stacks[0][1].shape[1] if stacks else 0
        ys = np.empty(int(start[-1]), dtype=np.int64)
        w = np.empty((int(start[-1]), k))
        for z, (ys_z, w_z) in enumerate(stacks):
            a, b = int(start[z]), int(start[z + 1])
            ys[a:b] = ys_z
            w[a:b] = w_z  # the same values, bit for bit: a copy
        del stacks
        self.adopt(d, (ys, w, start))
