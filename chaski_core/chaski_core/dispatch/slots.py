"""The record slots: where the trie keeps each event's bounds, and how candidates read them.

The bound of event y in trie node j is a slot; a candidate's bound is the tightest over the slots
on its root-to-leaf path. Owns the slots of one event and their folds (``SlotBounds``: level by
level, ``fold_ordered``; again below written slots alone, ``refold``; compiled as
``kernels.refold_slots``), the same cut to a table's live candidates on first read
(``CutSlotBounds``), and the edges grouped by event that say which slots an execution writes
(``EventEdges``). ``CandidateTable`` lays them out; ``ExecutionState`` reads and writes them.
"""

from __future__ import annotations

from collections.abc import Generator, Iterator, Sequence

import numpy as np
import numpy.typing as npt

from . import kernels
from .common import BoolArray, FloatArray, IntArray

__all__ = ["EventEdges", "SlotBounds", "CutSlotBounds"]


class EventEdges:
    """Edges grouped by an event: for event x, the ``owner`` node, the ``other`` event and ``w`` slices."""

    __slots__ = ("order", "other", "owner", "ptr", "slot", "w")

    def __init__(
        self,
        n: int,
        key: IntArray,
        owner: IntArray,
        other: IntArray,
        w: FloatArray,
        slot: IntArray,
        order: IntArray | None = None,
    ) -> None:
        # ``order``: the stable sort of ``key``, when the caller has it (a cut table's is its origin's, filtered)
        order = np.argsort(key, kind="stable") if order is None else order
        self.order = order
        self.ptr = np.searchsorted(key[order], np.arange(n + 1)).astype(np.int64)
        self.owner = owner[order]
        self.other = other[order]
        self.w = w[order]
        self.slot = slot[order]

    @classmethod
    def built(
        cls, n: int, key: IntArray, owner: IntArray, other: IntArray, w: FloatArray, slot: IntArray, order: IntArray
    ) -> Generator[int, None, EventEdges]:
        """``EventEdges(n, key, owner, other, w, slot, order)`` in slices (``CandidateTable.restrict_steps``)."""
        out = cls.__new__(cls)
        out.order = order
        out.ptr = np.searchsorted(key[order], np.arange(n + 1)).astype(np.int64)
        yield 2 * order.size
        out.owner = owner[order]
        out.other = other[order]
        yield 2 * order.size
        out.w = w[order]
        out.slot = slot[order]
        return out

    def row(self, x: int) -> tuple[IntArray, IntArray, FloatArray]:
        a, b = self.ptr[x], self.ptr[x + 1]
        return self.owner[a:b], self.other[a:b], self.w[a:b]

    def slots(self, x: int) -> IntArray:
        return self.slot[self.ptr[x] : self.ptr[x + 1]]


class SlotBounds:
    """Where the trie keeps one event's bound (upper or lower), and how candidates read it.

    The bound of event y in node j is a slot; a candidate's bound is the tightest over the
    slots on its root-to-leaf path. The event's slots are one range [a, b) of the flat vector.
    ``levels`` folds each slot into its nearest slotted ancestor (top-down), then ``cand``
    picks, per candidate, its deepest slot (-1: none, which reads the "none" value).
    """

    __slots__ = ("_steps", "_take", "_tree", "a", "b", "cand", "levels", "reads")

    def __init__(self, a: int, b: int, levels: list[tuple[IntArray, IntArray]], cand: npt.NDArray[np.int32]) -> None:
        self.a, self.b = a, b
        self.levels = levels
        self.cand = cand
        # the slots laid out level by level (``fold_ordered``): each level a range, its parents in
        # the ranges before it, so a level is folded with one gather and no scatter
        m = b - a
        top = np.ones(m, dtype=bool)
        for idx, _ in levels:
            top[idx] = False
        perm = np.concatenate([np.flatnonzero(top), *(idx for idx, _ in levels)]).astype(np.int64)
        pos = np.empty(m, dtype=np.int64)
        pos[perm] = np.arange(m)
        steps: list[tuple[int, int, IntArray]] = []
        r0 = m - sum(idx.size for idx, _ in levels)
        for idx, par in levels:
            steps.append((r0, r0 + idx.size, pos[par]))
            r0 += idx.size
        self._steps = steps
        #: the flat slots in that order (None: their own order, a plain slice)
        self._take: IntArray | None = None if (perm == np.arange(m)).all() else a + perm
        #: per candidate, the entry of ``fold_ordered`` it reads (-1: the "none" value, last)
        self.reads: npt.NDArray[np.int32] = np.where(cand >= 0, pos[np.maximum(cand, 0)] if m else -1, -1).astype(np.int32)
        self._tree: tuple[IntArray, IntArray] | None = None  # ``tree``

    def tree(self) -> tuple[IntArray, IntArray] | None:
        """Per slot, its parent slot (-1: none) and the end of its subtree (its descendants are the
        slots after it up to there), for ``refold``; None where the slots are not laid out parents
        first with each subtree a range (as the trie's preorder lays them out), checked: a
        subtree's range holds exactly as many slots as the subtree."""
        if self._tree is None:
            m = self.b - self.a
            up = np.full(m, -1, dtype=np.int64)
            for idx, par in self.levels:
                up[idx] = par
            end = np.arange(1, m + 1, dtype=np.int64)
            size = np.ones(m, dtype=np.int64)
            for idx, par in reversed(self.levels):  # deepest first: a level's ends are final when it is read
                np.maximum.at(end, par, end[idx])
                np.add.at(size, par, size[idx])
            ok = bool((up < np.arange(m)).all() and (end - np.arange(m) == size).all())
            self._tree = (up, end) if ok else (up, np.empty(0, dtype=np.int64))
        return self._tree if self._tree[1].size == self.b - self.a else None

    def below(self, rel: IntArray) -> tuple[IntArray, IntArray] | None:
        """The slots ``rel`` (positions in this event's range) and every slot below them, as disjoint
        ranges [starts, stops) in ascending order (``refold``); None where ``tree`` is None."""
        tree = self.tree()
        if tree is None:
            return None
        rel = np.sort(rel)
        rel = rel[np.append(True, rel[1:] != rel[:-1])] if rel.size else rel  # each once
        stop = tree[1][rel]
        # a slot inside an earlier one's subtree is in its range already (the subtrees nest)
        before = np.maximum.accumulate(np.concatenate([[0], stop[:-1]])) if rel.size else stop
        keep = rel >= before
        return np.ascontiguousarray(rel[keep]), np.ascontiguousarray(stop[keep])

    def refold(
        self, flat: FloatArray, lower: bool, vals: FloatArray | None, written: Sequence[tuple[IntArray, IntArray]]
    ) -> FloatArray:
        """``fold(flat, ...)`` (lower bounds: ``np.maximum`` from -inf; upper: ``np.minimum`` from +inf),
        the same values bit for bit. Given ``vals``, this fold of an earlier ``flat`` that differs
        from it in no slot outside the ranges ``written`` (``below``), only those ranges are folded
        again, into a copy (``kernels.refold_slots``, compiled)."""
        # from scratch: the numpy passes (the subtrees' ranges, ``tree``, are for folding again alone)
        refold = kernels.refold_slots
        tree = self.tree() if refold is not None and vals is not None else None
        if tree is None or vals is None or refold is None:
            return self.fold(flat, np.maximum if lower else np.minimum, -np.inf if lower else np.inf)
        out = vals.copy()
        flat = np.ascontiguousarray(flat)
        for starts, stops in written:
            refold(flat, self.a, tree[0], starts, stops, lower, out)
        return out

    def read(self, flat: FloatArray, tighter: np.ufunc, none: float) -> FloatArray:
        out: FloatArray = self.fold(flat, tighter, none)[self.cand]
        return out

    def fold(self, flat: FloatArray, tighter: np.ufunc, none: float) -> FloatArray:
        """Per slot, the tightest bound on its path (the last entry: the "none" value); a candidate
        reads the entry ``cand`` names (``read``), so some candidates can be read alone."""
        vals = np.empty(self.b - self.a + 1)
        vals[:-1] = flat[self.a : self.b]
        vals[-1] = none
        for idx, par in self.levels:
            vals[idx] = tighter(vals[idx], vals[par])
        return vals

    def fold_ordered(self, flat: FloatArray, tighter: np.ufunc, none: float) -> FloatArray:
        """``fold`` with the slots laid out level by level: the same values (each slot tightened by
        its folded parent, a level at a time, as ``fold`` does), in another order; a candidate
        reads the entry ``reads`` names."""
        m = self.b - self.a
        vals = np.empty(m + 1)
        if self._take is None:
            vals[:-1] = flat[self.a : self.b]
        else:
            np.take(flat, self._take, out=vals[:-1])
        vals[-1] = none
        for r0, r1, par in self._steps:
            seg = vals[r0:r1]
            tighter(seg, vals[par], out=seg)
        return vals

    def cut(self, kept: BoolArray, prefix: IntArray, ks: IntArray) -> SlotBounds:
        """These bounds on the table cut to the candidates ``ks``, whose slots are those ``kept``
        (``prefix``: per slot, how many kept slots come before it). A kept candidate's slotted
        ancestors, and a kept slot's, are all kept: the same nodes, renumbered, no walk up the trie."""
        mine = kept[self.a : self.b]
        local = np.append(np.where(mine, prefix[self.a : self.b] - prefix[self.a], -1), -1)  # -1: the "none" value
        levels = []
        for idx, par in self.levels:
            on = mine[idx]
            if on.any():
                levels.append((local[idx[on]], local[par[on]]))
        return SlotBounds(int(prefix[self.a]), int(prefix[self.b]), levels, local[self.cand[ks]].astype(np.int32))


class CutSlotBounds:
    """Per event, its bounds on a cut table: cut from the origin's on first read (``SlotBounds.cut``), so
    a move onto the live candidates pays only for the events read after it."""

    __slots__ = ("_cut", "_kept", "_ks", "_origin", "_prefix")

    def __init__(self, origin: list[SlotBounds] | CutSlotBounds, kept: BoolArray, prefix: IntArray, ks: IntArray) -> None:
        self._origin = origin
        self._kept, self._prefix, self._ks = kept, prefix, ks
        self._cut: list[SlotBounds | None] = [None] * len(origin)

    def __len__(self) -> int:
        return len(self._cut)

    def __getitem__(self, x: int) -> SlotBounds:
        hit = self._cut[x]
        if hit is None:
            hit = self._cut[x] = self._origin[x].cut(self._kept, self._prefix, self._ks)
        return hit

    def __iter__(self) -> Iterator[SlotBounds]:
        return (self[x] for x in range(len(self)))
