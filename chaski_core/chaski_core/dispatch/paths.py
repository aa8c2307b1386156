"""Shortest paths to and from one event over every candidate's D-tightened network at once, column by column.

The kernel behind the promises' distances (``RobotPromises._dist``): Bellman-Ford in sweeps over
the pending events in a fixed order, both ways, on a [event, candidate] array (an event's rows
relaxed as one array where they are few, else a row at a time: the same values). An entry is
lowered only by more than the time tolerance, and an event is relaxed again only where one of
its entries (pushing) or of its neighbours' (pulling) was lowered since it last was: relaxing it
where nothing changed leaves every entry as it is. So each candidate's column is computed from
that column alone, whatever other columns are computed with it: distances computed once for
many candidates may be cut to any of them (``DistCache``), and agree with a computation over
those candidates alone, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .common import TIME_EPS, BoolArray, FloatArray, IntArray

__all__ = ["Stack", "distances", "Dist", "DistCache"]

#: up to this many entries an event's rows are relaxed at once, as one array (small: in cache);
#: beyond, a row at a time through one row of scratch
_STACKED = 1 << 16

#: an event's claim edges: its pending neighbours and the weights [neighbour, column] to them
Stack = Callable[[int], tuple[IntArray, FloatArray]]


def distances(
    x: int, n: int, width: int, pending: BoolArray, stack: Stack, into: Sequence[set[int]]
) -> tuple[FloatArray, FloatArray]:
    """Per [event, column], the shortest path to ``x`` and from ``x`` over the pending events.

    ``stack(z)`` gives z's edges z -> y to pending y, ``into[y]`` the events z with an edge z -> y.
    A path's length is summed from ``x`` outwards both ways (from x: x's edge first; to x: x's
    edge last), and at most one sweep per pending event is made (Bellman-Ford's bound: a column
    with a negative cycle stops there).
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
