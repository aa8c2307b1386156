"""The exact window of an event over every component a partial execution leaves, without enumeration.

This module owns :class:`HullQuery` and :func:`exact_windows`. Given what has been executed so
far (each event's time, and who performed it), the *hull* of an event is the earliest and the
latest time at which some feasible component still consistent with that history lets it happen:
the window a maximally flexible dispatcher offers it. ``chaski simulate --candidates N``
dispatches on N drawn components, whose windows are inside the hull; measuring both side by side
says what the draw gives up (``bench/hull_windows.py``), and these are the queries a dispatcher on
implicit candidates would answer.

How. The history is folded into the relaxed network at the root (each executed event pinned to
its time after the epoch, each activity an executed event belongs to held to its performer), and
ICA-MAP's search (chaski_core.diagram: the same order, the same live prefixes) runs as a branch
and bound on the objective ``d[u, v]`` (latest ``x``: ``u`` the epoch, ``v = x``; earliest:
reversed). Distances only shrink down a path, so a node's ``d[u, v]`` bounds every component
below it: children are tried widest first and dropped once they cannot beat the best found. The
search is memoized on the diagram's residual key extended by ``u`` and ``v``
(``_Keys.key(extra=...)``; exact by the diagram's docstring, step 2), with an exact value for a
subproblem searched through and an upper bound for one cut by the bound. The answer is exact:
``tests/test_hull.py`` checks it against the component STNs enumerated one by one
(chaski_core.baseline). Its cost is a search, not a bounded call: ``HullStats`` counts it.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from .compile import _search_order, relax
from .diagram import Candidate, Prefixes, _Keys, _order_edges, decode_decisions
from .errors import ChaskiError
from .plan import Activity, Plan
from .stn import EPS, Matrix, add_edge_apsp

__all__ = ["History", "HullQuery", "HullStats", "exact_windows"]

#: event -> (its time, the agent that performed it, or None): plan times, the epoch's included
History = Mapping[str, tuple[float, str | None]]
#: the decisions (agent, position in its sequence) from one depth of a search down to its end
Tail = tuple[tuple[str, int], ...]


@dataclass
class HullStats:
    """What one query's search did."""

    expanded: int = 0  # search nodes whose children were generated
    memo_hits: int = 0
    seconds: float = 0.0


@dataclass
class HullQuery:
    """The hull queries of one plan after one history (times are plan times: the epoch at the time
    the history gives it, 0 if it has not been executed)."""

    plan: Plan
    history: History
    order: tuple[Activity, ...] = field(init=False)
    consistent: bool = field(init=False)
    last: HullStats = field(init=False, default_factory=HullStats)

    def __post_init__(self) -> None:
        plan = self.plan
        d0 = relax(plan)[0]
        self.order = tuple(_search_order(plan, d0))
        self._ep = plan.index[plan.epoch]
        self._orders: dict[tuple[int, bool], tuple[tuple[Activity, ...], _Keys, list[list[tuple[str, tuple[float, float]]]]]] = {}
        self._t0 = 0.0
        unknown = [e for e in self.history if e not in plan.index]
        if unknown:
            raise ChaskiError(f"{plan.name}: the history names events the plan does not have: {', '.join(unknown)}")
        if plan.epoch in self.history:
            self._t0 = float(self.history[plan.epoch][0])
        performer: dict[str, str] = {}
        self.consistent = True
        for e, (_, who) in self.history.items():
            act = plan.owner[e]
            if act is None or who is None:
                continue
            if performer.setdefault(act, who) != who:
                self.consistent = False  # one activity, two performers: no component has that
        self._performer = performer
        d = d0.copy()
        for e, (t, _) in self.history.items():
            x, at = plan.index[e], float(t) - self._t0
            if x == self._ep:
                continue
            self.consistent = self.consistent and add_edge_apsp(d, self._ep, x, at) and add_edge_apsp(d, x, self._ep, -at)
        self._root = d

    def latest(self, event: str) -> float:
        """The latest plan time ``event`` can happen at in some component the history leaves
        (``inf``: no bound; ``-inf``: no component is left)."""
        return self._t0 + self._best(self._ep, self._index(event))

    def earliest(self, event: str) -> float:
        """The earliest plan time, likewise (``inf``: no component is left)."""
        return self._t0 - self._best(self._index(event), self._ep)

    def window(self, event: str) -> tuple[float, float]:
        return self.earliest(event), self.latest(event)

    def witnesses(self, event: str, beat: tuple[float, float] | None = None) -> tuple[Candidate | None, Candidate | None]:
        """A component the history leaves in which ``event`` takes its earliest time, and one in
        which it takes its latest (None where no component is left). With ``beat``, a window some
        components already give, only where the exact bound lies beyond it (None where it does
        not): the search then starts from that bound and cuts whatever cannot pass it."""
        x = self._index(event)
        early = -math.inf if beat is None else self._t0 - beat[0]
        late = -math.inf if beat is None else beat[1] - self._t0
        return self._best_with(x, self._ep, early)[1], self._best_with(self._ep, x, late)[1]

    def any_component(self) -> bool:
        """Whether some feasible component agrees with the history (a search stopped at the first)."""
        return self.a_component() is not None

    def a_component(self) -> Candidate | None:
        """The first feasible component found that agrees with the history (None if none does)."""
        return self._best_with(self._ep, self._ep)[1]

    def sample(self, n: int, seed: int = 0) -> list[Candidate]:
        """``n`` distinct feasible components that agree with the history (all of them if fewer do).

        Each is found by a descent from the root that picks, at every node, one of the children
        it has not used up at random (one stream, ``seed``): a child is used up once every
        component below it has been found, so each descent finds a new component while one is left,
        and a subproblem found dead is skipped wherever its key comes again (the diagram's keys).
        Spread, not uniform: each decision's open children are equally likely.
        """
        if n < 1:
            raise ChaskiError(f"a sample needs at least one component, not {n}")
        self.last = HullStats()
        if not self.consistent:
            return []
        t = time.perf_counter()
        order, keys, options = self._search_for(self._ep, True)
        descent = _Descent(self, order, keys, options, random.Random(seed))
        found: list[Tail] = []
        _, live = keys.key(self._root, descent.seqs, 0)
        while len(found) < n:
            tail = descent.down(0, self._root, live, ())
            if tail is None:
                break  # every component that agrees has been found
            found.append(tail)
        self.last.seconds = time.perf_counter() - t
        return [decode_decisions(self.plan, order, tail) for tail in found]

    def _index(self, event: str) -> int:
        if event not in self.plan.index:
            raise ChaskiError(f"{self.plan.name}: no event {event!r} in the plan")
        return self.plan.index[event]

    def _search_for(
        self, target: int, late: bool
    ) -> tuple[tuple[Activity, ...], _Keys, list[list[tuple[str, tuple[float, float]]]]]:
        """The search order of one query, its keys and each depth's options.

        Any order gives the same answer; the bound (``d[u, v]`` at a node) is only tight once
        what decides it is placed, so the activities the history has started come first (one
        option each, their times pinned), then the target's own, then the rest: for a latest
        time the latest first (what must follow the target), for an earliest one the earliest
        first (what must precede it).
        """
        act = self.plan.owner[self.plan.events[target]]
        key = (target if act is not None else -1, late)
        if key not in self._orders:
            ranked = list(self.order) if late else list(reversed(self.order))
            order = sorted(ranked, key=lambda a: (a.id not in self._performer, a.id != act, ranked.index(a)))
            options = [
                [(g, b) for g, b in a.options.items() if a.id not in self._performer or self._performer[a.id] == g] for a in order
            ]
            self._orders[key] = (tuple(order), _Keys(self.plan, order), options)
        return self._orders[key]

    def _best(self, u: int, v: int) -> float:
        """The largest ``d[u, v]`` over the components left (``-inf`` if none)."""
        return self._best_with(u, v)[0]

    def _best_with(self, u: int, v: int, floor: float = -math.inf) -> tuple[float, Candidate | None]:
        """The largest ``d[u, v]`` and a component that has it (``-inf`` and None if none is left,
        or none passes ``floor``)."""
        t = time.perf_counter()
        self.last = HullStats()
        if not self.consistent:
            return -math.inf, None
        seqs: dict[str, list[Activity]] = {g: [] for g in self.plan.agents}
        late = u == self._ep
        order, keys, options = self._search_for(v if late else u, late)
        search = _Search(self, order, keys, options, u, v, seqs)
        _, live = keys.key(self._root, seqs, 0, (u, v))
        got, tail = search.value(0, self._root.copy(), live, floor)
        self.last.seconds = time.perf_counter() - t
        if got == -math.inf:
            return got, None
        return got, decode_decisions(self.plan, order, tail)


def _timed(d: Matrix, s: int, e: int, lo: float, hi: float) -> Matrix | None:
    """A copy of ``d`` with the activity from ``s`` to ``e`` lasting [lo, hi] (None if inconsistent)."""
    child = d.copy()
    return child if add_edge_apsp(child, s, e, hi) and add_edge_apsp(child, e, s, -lo) else None


def _placed(d: Matrix, ix: Mapping[str, int], act: Activity, seq: Sequence[Activity], pos: int) -> Matrix | None:
    """A copy of ``d`` with ``act`` at ``pos`` of its agent's sequence ``seq`` (None if inconsistent)."""
    child = d.copy()
    return child if all(add_edge_apsp(child, a, b, w) for _, (a, b, w) in _order_edges(ix, act, seq, pos)) else None


class _Search:
    """One branch and bound on ``d[u, v]`` (module docstring)."""

    def __init__(
        self,
        q: HullQuery,
        order: tuple[Activity, ...],
        keys: _Keys,
        options: list[list[tuple[str, tuple[float, float]]]],
        u: int,
        v: int,
        seqs: dict[str, list[Activity]],
    ) -> None:
        self.q, self.order, self.keys, self.options = q, order, keys, options
        self.u, self.v, self.seqs = u, v, seqs
        self.memo: dict[bytes, tuple[float, bool, Tail]] = {}  # key -> (value, exact, decisions) or (upper bound, False, ())

    def value(self, k: int, d: Matrix, live: Prefixes, floor: float) -> tuple[float, Tail]:
        """The best ``d[u, v]`` below this node and the decisions that reach it, if it beats
        ``floor``; else a value at most ``floor``."""
        q, u, v = self.q, self.u, self.v
        if k == len(self.order):
            return float(d[u, v]), ()
        q.last.expanded += 1
        ix = q.plan.index
        act = self.order[k]
        s, e = ix[act.start], ix[act.end]
        children: list[tuple[float, str, int, Matrix]] = []
        for agent, (lo, hi) in self.options[k]:
            child = _timed(d, s, e, lo, hi)
            if child is None:
                continue
            seq = self.seqs[agent]
            prefix = live[q.plan.agents.index(agent)][0]
            for pos in range(len(prefix) + 1):
                grand = _placed(child, ix, act, seq, pos)
                if grand is not None:
                    children.append((float(grand[u, v]), agent, pos, grand))
        children.sort(key=lambda c: -c[0])
        best, found = floor, -math.inf
        tail: Tail = ()
        for bound, agent, pos, grand in children:
            if bound <= best + EPS:
                break  # sorted: no later child can beat it either
            seq = self.seqs[agent]
            seq.insert(pos, act)
            key, child_live = self.keys.key(grand, self.seqs, k + 1, (u, v))
            got, below = self._lookup(key, k + 1, grand, child_live, best)
            del seq[pos]
            if got > best:
                best = found = got
                tail = ((agent, pos), *below)
        return found, tail

    def _lookup(self, key: bytes, k: int, d: Matrix, live: Prefixes, floor: float) -> tuple[float, Tail]:
        known = self.memo.get(key)
        if known is not None:
            val, exact, tail = known
            if exact or val <= floor + EPS:
                self.q.last.memo_hits += 1
                return (val, tail) if exact else (-math.inf, ())
        got, tail = self.value(k, d, live, floor)
        # above the floor the value is exact (every cut child was at most the best found), and one
        # key has the same decisions below it (chaski_core.diagram); at or below the floor, the
        # floor bounds the subproblem
        self.memo[key] = (got, True, tail) if got > floor else (floor, False, ())
        return got, tail


class _Descent:
    """The descents of :meth:`HullQuery.sample`: per search node reached (by its decisions), the
    children not used up yet; the keys of dead subproblems; the nodes that have given a component."""

    def __init__(
        self,
        q: HullQuery,
        order: tuple[Activity, ...],
        keys: _Keys,
        options: list[list[tuple[str, tuple[float, float]]]],
        rng: random.Random,
    ) -> None:
        self.q, self.order, self.keys, self.options, self.rng = q, order, keys, options, rng
        self.seqs: dict[str, list[Activity]] = {g: [] for g in q.plan.agents}
        self.open: dict[Tail, list[tuple[str, float, float, int]]] = {}
        self.dead: set[bytes] = set()
        self.fertile: set[Tail] = set()

    def down(self, k: int, d: Matrix, live: Prefixes, path: Tail) -> Tail | None:
        """The decisions from depth ``k`` to a component below the node ``path`` not found before
        (None if there is none left); marks what it used up."""
        q = self.q
        if k == len(self.order):
            if path in self.fertile:
                return None  # given before: only the root of a plan without activities is asked twice
            self.fertile.add(path)
            return ()
        if path not in self.open:
            q.last.expanded += 1
            self.open[path] = [
                (agent, lo, hi, pos)
                for agent, (lo, hi) in self.options[k]
                for pos in range(len(live[q.plan.agents.index(agent)][0]) + 1)
            ]
        left = self.open[path]
        ix = q.plan.index
        act = self.order[k]
        s, e = ix[act.start], ix[act.end]
        while left:
            i = self.rng.randrange(len(left))
            agent, lo, hi, pos = left[i]
            seq = self.seqs[agent]
            timed = _timed(d, s, e, lo, hi)
            child = None if timed is None else _placed(timed, ix, act, seq, pos)
            if child is None:
                left.pop(i)
                continue
            seq.insert(pos, act)
            key, child_live = self.keys.key(child, self.seqs, k + 1)
            step = (*path, (agent, pos))
            below = None if key in self.dead else self.down(k + 1, child, child_live, step)
            del seq[pos]
            if below is None:
                if step not in self.fertile:
                    self.dead.add(key)  # no component at all below: the same wherever the key comes
                left.pop(i)
                continue
            self.fertile.add(path)
            if k + 1 == len(self.order) or not self.open.get(step):
                left.pop(i)  # the child has given its last component
            return ((agent, pos), *below)
        return None


def exact_windows(plan: Plan, history: History, events: Iterable[str] | None = None) -> dict[str, tuple[float, float]]:
    """Each event's hull (earliest, latest) after ``history`` (the events not executed, unless
    ``events`` says which); empty if no component agrees with the history."""
    q = HullQuery(plan, history)
    if not q.any_component():
        return {}
    names: Sequence[str] = list(events) if events is not None else [e for e in plan.events if e not in history]
    return {e: q.window(e) for e in names}
