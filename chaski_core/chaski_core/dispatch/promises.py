"""Promises to running robots and the robot commands: what a finish window promises, and the test that keeps it.

Starting an activity commands its robot "be done within [lo, hi]"; every agent computes that
window from the same history (``_promise_steps``), so each knows what every running robot was
promised. A *witness* is a live candidate, not doomed, in which every running robot may finish
anywhere in its window, jointly with the others (``_witnesses``, with the D-aware distances to
and from each running end, ``_dist``); the grant rule (``grantable``) grants a claim only if
one stays (``_room``, in closed form). The proof sketch is in the package docstring.

A promise's witnesses are those that held it when it was made (its distances are computed for
them alone, ``_Kept.keep``): a candidate that did not, because another running robot's window
ruled it out, does not become one when that robot is done. Sound (the witnesses only ever
shrink, and the grant rule keeps one), but less flexible than it could be: in
milestones-m2-a3-s805 left's own schedule for P2_3, ruled out while P2_1 ran, stayed ruled out
after it ended, and only right's schedule for P2_3 was left to keep to.

The part ``RobotPromises`` owns the promises (``finish``: activity -> [lo, hi]; the distances kept
with each), what this agent's robot is running and the robot commands (``_command_robots``), and
the memo of what the parts derive from the state and the promises whatever the time (``_memo``:
a claim's room, the finish windows, the options' bounds), kept until either changes. It
reads the execution state and the D-aware windows (``SettleWindows``); the state tells it of
every move onto the live candidates and every drop of candidates (``on_move``, ``on_alive``).
"""

from __future__ import annotations

import itertools
import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..protocol import Claim, EndActivity, StartActivity
from .common import TIME_EPS, BoolArray, FloatArray, IntArray, Output
from .paths import Dist, Edges, distances
from .settle import SettleWindows
from .slices import ALONE, Steps, drain
from .state import ExecutionState
from .table import CandidateTable

__all__ = ["RobotPromises"]

#: per table, per settle interval D: its claim graph for the distances (``RobotPromises._edges``);
#: dropped with the table
_EDGES: weakref.WeakKeyDictionary[CandidateTable, dict[float, Edges]] = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class _Kept:
    """What keeping one promise needs, per candidate: the D-aware distances [event, candidate] to and
    from the activity's end, the candidates they were computed for (its witnesses when it was made),
    and how long after its robot is done the end is claimed at the latest (D, or 2D for a hand-over)."""

    to: Dist
    fr: Dist
    keep: BoolArray
    lag: FloatArray

    def cut(self, cols: IntArray) -> _Kept:
        return _Kept(self.to.cut(cols), self.fr.cut(cols), self.keep[cols], self.lag[cols])


class RobotPromises:
    """The promises made to running robots and this agent's robot commands, over the execution state
    and its D-aware windows (``windows``), which it reads."""

    def __init__(self, state: ExecutionState, windows: SettleWindows) -> None:
        self.state = state
        self.windows = windows
        self.settle = state.config.settle  # D
        self.running: int | None = None  # activity index my robot is doing
        #: per running activity (any agent's): the finish window its robot was promised, and per
        #: candidate the D-aware distances to and from its end ([event, candidate], ``_dist``)
        #: with the candidates they were computed for (the promise's witnesses when it was made)
        self.finish: dict[int, tuple[float, float]] = {}
        self._pdist: dict[int, _Kept] = {}
        self._wit_cache: dict[frozenset[int], BoolArray] = {}  # until the next change of state
        #: what is derived from the state and the promises, kept while neither changes (``_memo``)
        self._memos: tuple[tuple[int, int, int], dict[Any, Any]] = ((-1, -1, -1), {})
        self._version = 0  # bumped by every change of the promises (``_changed``)
        #: while claims are resolved: the later claims of the same instant (``_resolve``), which a
        #: promise made now must leave room for where they are their event's last chance
        self.queued: list[Claim] = []
        #: the table whose claim graph the distances read (``_edges``), and the current table's
        #: candidates among its columns (None: the current table)
        self._graph_of: tuple[CandidateTable, IntArray | None] = (state.table, None)
        state.on_move.append(self._moved)
        state.on_alive.append(self._alive_changed)

    def _memo(self) -> dict[Any, Any]:
        """A dict for what the parts derive from the state and the promises alone (whatever the time),
        emptied whenever either changes (``ExecutionState.version``, ``_changed``): the calls that
        find nothing changed read it instead of computing it again. Its arrays are never written."""
        stamp = (id(self.state.table), self.state.version, self._version)
        if self._memos[0] != stamp:
            self._memos = (stamp, {})
        return self._memos[1]

    def _changed(self) -> None:
        """The promises changed (made, kept, dropped, cut): what was derived from them is to be found anew."""
        self._version += 1
        self._wit_cache.clear()

    def _finish_bounds(self, act: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Per candidate, the earliest and the latest time the robot doing ``act`` may be done.

        Its end is claimed one settle interval after the robot is done, inside the end's D-aware
        window (which already holds what must follow the end: the next activity a claim later, a
        milestone in the same claim, see ``_ride_along``). Where the end is a hand-over, simultaneous
        with the end of another agent's activity, the claim also waits for that agent's Ready
        message (less than D on the way): one settle interval more, on both sides.
        """
        memo = self._memo()
        hit: tuple[FloatArray, FloatArray, FloatArray] | None = memo.get(("finish", act))
        if hit is not None:
            return hit
        t = self.state.table
        self.state.spend()
        x = int(t.end_ev[act])
        lb, ub = self.state.group_window(x)
        d_lo, d_hi, _ = self.windows.d_bounds()
        lb, ub = np.maximum(lb, d_lo[x]), np.minimum(ub, d_hi[x])
        lag = np.full(t.K, self.settle)
        for y in t.partners[x]:
            b = int(t.act_of_event[y])
            if t.is_end[y] and b != act:
                lag = np.where((t.group[y] == t.group[x]) & (t.perf_k[b] != t.perf_k[act]), 2 * self.settle, lag)
        hit = memo[("finish", act)] = (lb - lag, ub - lag, lag)
        return hit

    def grantable(self, events: Sequence[int], performers: Sequence[int], time: float) -> BoolArray:
        """The grant rule: the candidates allowing the claim (``batch_mask``), or none if granting it
        would leave no witness (``_witnesses``) for the finish windows promised to running robots."""
        return self.keep_promises(events, time, self.state.batch_mask(events, performers, time))

    def keep_promises(self, events: Sequence[int], time: float, mask: BoolArray) -> BoolArray:
        """``grantable`` on the candidates ``mask`` that allow the claim (``batch_mask``)."""
        if not mask.any():
            return mask
        room = self._room(events)
        if room is None:
            return mask
        w, a, b = room
        d_lo, d_hi, _ = self.windows.d_bounds()
        ok = mask & w & (a <= time + TIME_EPS) & (time <= b + TIME_EPS)
        for x in events:  # the witness stays completable: the claim is inside its D-aware windows
            ok &= (d_lo[x] <= time + TIME_EPS) & (time <= d_hi[x] + TIME_EPS)
        return mask if ok.any() else np.zeros(self.state.table.K, dtype=bool)

    def room_reads_bounds(self, events: Sequence[int]) -> bool:
        """Whether ``keep_promises`` for ``events`` (on some candidate) reads the D-aware bounds: the
        room kept is not None, or is to be found and there are promises to keep (``_room_now``)."""
        memo = self._memo()
        key = ("room", tuple(events))
        if key in memo:
            return memo[key] is not None
        t = self.state.table
        return bool(self.finish) or any(t.is_start[x] and int(t.end_ev[t.act_of_event[x]]) not in events for x in events)

    def _room(self, events: Sequence[int]) -> tuple[BoolArray, FloatArray, FloatArray] | None:
        """Which candidates stay witnesses when ``events`` are claimed, and when: per candidate the
        earliest and latest claim time that keep every promise (None: nothing to keep).

        Fixing an event e at tau caps the end x of a running activity at tau + dist(e, x) and
        floors it at tau - dist(x, e) (distances in the candidate's D-tightened network); the
        promise [lo, hi] needs x claimable anywhere in [lo + D, hi + lag] (lag: D, or 2D for a
        hand-over, see ``_finish_bounds``). An activity the claim
        starts needs a promise too: a window, however short, that the others leave its robot.
        """
        memo = self._memo()
        key = ("room", tuple(events))
        if key in memo:
            hit: tuple[BoolArray, FloatArray, FloatArray] | None = memo[key]
            return hit
        hit = memo[key] = self._room_now(events)
        return hit

    def _room_now(self, events: Sequence[int]) -> tuple[BoolArray, FloatArray, FloatArray] | None:
        """``_room``, computed."""
        t = self.state.table
        self.state.spend()
        starts = [int(t.act_of_event[x]) for x in events if t.is_start[x]]
        new = [j for j in starts if int(t.end_ev[j]) not in events]
        if not self.finish and not new:
            return None
        skip = frozenset(j for j in (int(t.act_of_event[x]) for x in events if t.is_end[x]) if j in self.finish)
        w = self._witnesses(skip)
        if not w.any():
            return None  # already broken (a missed claim, a peer's execution): nothing left to keep
        a = np.full(t.K, -np.inf)
        b = np.full(t.K, np.inf)
        ev = list(events)
        d_lo = self.windows.d_bounds()[0]
        for j in sorted(self.finish):
            if j in skip:
                continue
            lo, hi = self.finish[j]
            p = self._pdist[j]
            first = np.maximum(lo + self.settle, d_lo[int(t.end_ev[j])])  # j's end claimed no sooner
            if math.isfinite(lo) and math.isfinite(hi):
                # on the columns the distances hold alone: elsewhere they are +inf, so the bounds
                # there are -inf and +inf (the lag is finite), which leave a and b as they are
                a[p.to.cols] = np.maximum(a[p.to.cols], hi + p.lag[p.to.cols] - p.to.data[ev].min(axis=0))
                b[p.fr.cols] = np.minimum(b[p.fr.cols], first[p.fr.cols] + p.fr.data[ev].min(axis=0))
            else:  # inf - inf: NaN where the distances are +inf, as every column computes it
                np.maximum(a, hi + p.lag - p.to.least(ev), out=a)
                np.minimum(b, first + p.fr.least(ev), out=b)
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
        another promise i if j's end may come that much after i's: hi_j + lag_j - first_i at most
        dist(x_i, x_j), where first_i, the soonest i's end is claimed, is lo_i + D or its D-aware
        earliest time if later (a hand-over's end, whose robot may be done 2D before it: the
        twelfth dead end, three-k4-h1-s441 on one candidate, was this test taking lo_i + D and
        leaving a hand-over no window). The other way round is the same test from j's side. Ends
        of one group (a hand-over) are one claim: nothing to check between them.
        """
        hit = self._wit_cache.get(skip)
        if hit is not None:
            return hit
        t = self.state.table
        _, _, doomed = self.windows.d_bounds()
        self.state.spend()
        w = self.state.alive & ~doomed
        d_lo = self.windows.d_bounds()[0]
        live = [j for j in sorted(self.finish) if j not in skip]
        for j in live:
            lo_j, hi_j = self.finish[j]
            early, late, _ = self._finish_bounds(j)
            pj = self._pdist[j]
            w &= pj.keep & (early <= lo_j + TIME_EPS) & (hi_j <= late + TIME_EPS)
            x = int(t.end_ev[j])
            for i in live:
                if i != j:
                    pi, xi = self._pdist[i], int(t.end_ev[i])
                    # i's end is claimed no sooner than D after its robot's earliest, nor than its
                    # D-aware earliest (a hand-over's, up to 2D after, waits for it)
                    first_i = np.maximum(self.finish[i][0] + self.settle, d_lo[xi])
                    apart = pi.fr[x] >= hi_j + pj.lag - first_i - TIME_EPS
                    w &= apart | (t.group[x] == t.group[xi])
        self._wit_cache[skip] = w
        return w

    def _promise_steps(self, act: int, now: float) -> Steps[None]:
        """The finish window promised to the robot that starts ``act`` at ``now`` (any agent's), in
        three steps (``slices``: the distances, the narrowing, the choice), each a few milliseconds
        over the two-arm plan's candidates; the promise is made at the last one.

        Per candidate that keeps the promises made so far, the window its robot may finish in:
        from its earliest end less D (not before now) to its deadline, narrowed so that the end may
        come anywhere in it whenever the other running robots finish in theirs. The promise is the
        latest deadline any of them within reach allows (``_out_of_reach``), from the earliest start
        those allow; the candidates whose windows hold it are its witnesses. Every agent computes the
        same from the same history.
        """
        t = self.state.table
        x = int(t.end_ev[act])
        base = self._witnesses()
        self.state.spend(2 * t.n)
        early, late, lag = self._window_for(act, frozenset())
        lo_k = np.maximum(now, early)
        valid = base & (lo_k <= late + TIME_EPS)
        to, fr = self._dist(x, valid)
        yield None
        lo_k, hi_k = self._before_the_end(x, to, fr, lo_k, late, lag, now)
        yield None
        hi_k = self._leave_the_queued(x, to, fr, lo_k, hi_k, lag, now)
        valid &= lo_k <= hi_k + TIME_EPS
        if valid.any():
            # the window is chosen among the witnesses within reach where there are some; all that
            # hold it keep it, those out of reach too (one may be a claim in flight's only room)
            within = valid & ~self._out_of_reach(now, valid)
            choose = within if within.any() else valid
            hi = float(hi_k[choose].max())
            top = valid & (hi_k >= hi - TIME_EPS)
            lo = float(lo_k[top & choose].min())
            keep = top & (lo_k <= lo + TIME_EPS)
        else:
            # no candidate keeps this promise with the others: the widest window, and no witness
            pool = base if base.any() else self.state.alive
            lo = max(now, float(early[pool].min())) if pool.any() else now
            hi = float(late[pool].max()) if pool.any() else lo
            keep = np.zeros(t.K, dtype=bool)
            self.state.log.append(f"{now:.3f} no candidate can keep a finish window for {t.activities[act]} with the others")
        self.finish[act] = (lo, max(lo, hi))
        self._pdist[act] = _Kept(to, fr, keep, lag)
        self._changed()

    def carry(self, promises: Sequence[tuple[int, float, float, BoolArray]], known: BoolArray, now: float) -> None:
        """Take over the promises a dispatcher on another table made (``grow``), in the order it made
        them: per running activity its commanded window [lo, hi] and which columns of this table
        were its witnesses there. A column that was there (``known``) keeps the promise iff it was a
        witness; a new one iff a promise made now (``_promise_steps``) could have been that window
        for it: its robot may be done anywhere in it jointly with the promises taken over before,
        and every pending event its end waits for has one time that suits every finish. The
        distances are those of now, over the events still pending (the proof sketch's)."""
        t = self.state.table
        self.finish.clear()
        self._pdist.clear()
        self._changed()
        for act, lo, hi, kept in promises:
            x = int(t.end_ev[act])
            base = self._witnesses()
            early, late, lag = self._window_for(act, frozenset())
            room = kept | (base & ~known & (early <= lo + TIME_EPS) & (hi <= late + TIME_EPS))
            to, fr = self._dist(x, room)
            # narrowed as a promise made now would be, from the window itself (its own condition)
            lo_k, hi_k = self._before_the_end(x, to, fr, np.full(t.K, lo), late, lag, now)
            fresh = room & ~known & (lo_k <= lo + TIME_EPS) & (hi <= hi_k + TIME_EPS)
            self.finish[act] = (lo, hi)
            self._pdist[act] = _Kept(to, fr, kept | fresh, lag)
            self._changed()

    def _queued_events(self) -> set[int]:
        """The events of the claims still queued for resolution at this instant."""
        t = self.state.table
        return {t.index[e] for c in self.queued for e in c.events if e in t.index}

    def _out_of_reach(self, now: float, among: BoolArray) -> BoolArray:
        """The candidates that need an event not yet executed after ``now`` but before ``now + D``.

        Only a claim already in flight can give that event such a time (a claim made from ``now`` on
        lands at ``now + D`` at the soonest), and which claims are in flight differs between agents,
        so such a candidate may already be dead. Seen: a robot promised the window of a schedule
        whose next start, claimed by nobody, was due 2.5 ms after the promise; the schedule died and
        took the promise with it. Uses the history alone, so every agent finds the same. The
        events of the claims still queued for this instant are left out: they come at ``now``.
        Only the candidates of ``among`` are looked at (the others are reported in reach).
        """
        t = self.state.table
        out = np.zeros(t.K, dtype=bool)
        cols = np.flatnonzero(among)
        if cols.size < 2:
            return out  # one candidate or none: nothing to choose between
        queued = self._queued_events()
        events = [y for y in np.flatnonzero(~self.state.executed).tolist() if y not in queued]
        rows = self.windows.d_bounds()[1][np.ix_(np.asarray(events, dtype=np.intp), cols)]
        out[cols] = ((rows > now + TIME_EPS) & (rows < now + self.settle - TIME_EPS)).any(axis=0)
        return out

    def _before_the_end(
        self, x: int, to: Dist, fr: Dist, lo: FloatArray, hi: FloatArray, lag: FloatArray, now: float
    ) -> tuple[FloatArray, FloatArray]:
        """The window [lo, hi] narrowed for the pending events y that must come before the end x.

        Such a y is claimed before the robot is done (x waits for it), so at a time chosen before the
        finish is known, and it must suit every finish in the window: x comes within dist(y, x) after
        y and at least -dist(x, y) after it, so y needs a time in [hi + lag - dist(y, x),
        lo + D + dist(x, y)], inside its D-aware window (the claim test, ``_room``, then gives y
        exactly that). Where that leaves nothing, the candidate gets no window. Where y starts an
        activity, its end is such an event too: its robot's window is fixed at y, and the robot may
        be done anywhere in it, so one time of that end must suit every finish as well.

        The soonest y can come is not before ``now + D`` (a claim made from now on), or ``now`` if a
        claim of this instant still to be resolved holds it: its D-aware earliest time counts from
        the history alone, and may be now or before (random-n3-a2-s432: the window of A1 began
        where A2's start was due at the very instant A1 started, and no claim held it; its only
        room left was gone, and with it the promise).
        """
        t = self.state.table
        d_lo, d_hi, _ = self.windows.d_bounds()
        rows = [y for y in np.flatnonzero(~self.state.executed).tolist() if y != x]
        c = fr.cols  # the candidates the distances were computed for: elsewhere nothing moves
        if not rows or not c.size:
            return lo, hi
        self.state.spend(2 * len(rows), c.size)
        lo_c, hi_c, lag_c = lo[c], hi[c], lag[c]
        rows_a = np.asarray(rows, dtype=np.int64)
        # before x by a path over the pending events, or by the windows alone: y's D-aware latest
        # before x's soonest claim (concurrent-p1-a3-s39: C1a's start at most 2 s after C1b's, done,
        # so only its window held it before C1b's end, and the path went through the executed start)
        first = lo_c + self.settle - TIME_EPS
        found = (fr.data[rows_a] < -TIME_EPS) | (np.take(d_hi[rows_a], c, axis=1) < first)
        some: list[bool] = np.asarray(found.any(axis=1)).tolist()
        before = {y: found[r] for r, y in enumerate(rows) if some[r]}  # per event, its candidates
        queued = self._queued_events()
        soon = {y: np.maximum(d_lo[y, c], now if y in queued else now + self.settle) for y in before}
        # an activity started before x's end has its robot's window fixed then, before the finish is
        # known: its end, too, needs one time that suits every finish (random-n5-a2-s1530: A1 and A2
        # must end within 2 s of each other, A2 is started while A1 runs; A1's window was wider than
        # that band, so no window was left for A2's robot and A2's start was never granted). It comes
        # no sooner than its start's soonest plus the shortest duration and the claim's D (so than
        # a claim of it could, too). So does one started at this instant whose promise comes after
        # this one (in one claim with x's start: concurrent-p2-a2-s29, C1a and C1b started
        # together, C1a's promise took all)
        ends: list[tuple[int, FloatArray, BoolArray]] = []
        for y, m in before.items():
            if t.is_start[y] and t.end_ev[t.act_of_event[y]] != x:
                ends.append((int(t.act_of_event[y]), soon[y], m))
        for b in np.flatnonzero(self.state.executed[t.start_ev] & ~self.state.executed[t.end_ev]).tolist():
            if b not in self.finish and t.end_ev[b] != x:
                ends.append((b, np.full(c.size, now), np.ones(c.size, dtype=bool)))
        gx = t.group[x][c]
        for b, begin, some_k in ends:
            z = int(t.end_ev[b])
            m = some_k & (t.group[z][c] != gx)  # a hand-over's ends are one claim: x's own time
            if m.any():
                soon[z] = np.maximum(d_lo[z, c], begin + t.shortest[b][t.perf_k[b][c]] + self.settle)
                before[z] = before[z] | m if z in before else m
        if not before:
            return lo, hi
        ys = list(before)
        mask = np.array([before[y] for y in ys])  # [row, column]
        soon_r = np.array([soon[y] for y in ys])
        fr_r, to_r, dhi_r = fr.data[ys], to.data[ys], d_hi[np.ix_(np.asarray(ys, dtype=np.int64), c)]
        # not before y can come, and then late enough for the claim of x; then one time of y for
        # every finish
        lo_c = np.maximum(lo_c, np.where(mask, soon_r - self.settle - fr_r, -np.inf).max(axis=0))
        cap = np.minimum(lo_c + self.settle + fr_r + to_r, dhi_r + to_r) - lag_c
        hi_c = np.minimum(hi_c, np.where(mask, cap, np.inf).min(axis=0))
        lo, hi = lo.copy(), hi.copy()
        lo[c], hi[c] = lo_c, hi_c
        return lo, hi

    def _leave_the_queued(
        self, x: int, to: Dist, fr: Dist, lo: FloatArray, hi: FloatArray, lag: FloatArray, now: float
    ) -> FloatArray:
        """The window's top lowered so that a claim of this instant still to be resolved stays grantable
        where it is its event's last chance.

        A claim of e at ``now`` is granted only if the end x cannot come later than now + dist(e, x)
        (``_room``). Where no later claim could give e a time (its latest one, by its D-aware window
        or by coming before x, is within D of now), the promise leaves it that: hi <= now +
        dist(e, x) - lag, if a window is left at all (else e's event is lost there either way).
        """
        t = self.state.table
        queued = sorted(self._queued_events() - {x})
        if not queued:
            return hi
        _, d_hi, _ = self.windows.d_bounds()
        for e in queued:
            if self.state.executed[e]:
                continue
            last = np.minimum(d_hi[e], lo + self.settle + fr[e])
            now_or_never = (last < now + self.settle - TIME_EPS) & (t.group[e] != t.group[x])
            room = now + to[e] - lag
            hi = np.where(now_or_never & (room >= lo - TIME_EPS), np.minimum(hi, room), hi)
        return hi

    def _window_for(self, act: int, skip: frozenset[int]) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Per candidate, the earliest and latest the robot doing ``act`` may be done such that its end
        may come anywhere in between whenever the other running robots (but ``skip``) finish in their
        windows; and the lag of its end's claim after the robot is done (``_finish_bounds``)."""
        memo = self._memo()
        hit: tuple[FloatArray, FloatArray, FloatArray] | None = memo.get(("window", act, skip))
        if hit is not None:
            return hit
        t = self.state.table
        self.state.spend()
        x = int(t.end_ev[act])
        early, late, lag = self._finish_bounds(act)
        lo, hi = early.copy(), late.copy()
        d_lo_all = self.windows.d_bounds()[0]
        d_lo = d_lo_all[x]
        for i in sorted(self.finish):
            if i in skip or i == act:
                continue
            lo_i, hi_i = self.finish[i]
            p = self._pdist[i]
            apart = t.group[x] != t.group[int(t.end_ev[i])]
            first_i = np.maximum(lo_i + self.settle, d_lo_all[int(t.end_ev[i])])  # i's end claimed no sooner
            hi = np.where(apart, np.minimum(hi, first_i - lag + p.fr[x]), hi)
            need = hi_i + p.lag - p.to[x]  # x's claim no sooner than this
            lo = np.where(apart & (d_lo < need - TIME_EPS), np.maximum(lo, need - self.settle), lo)
        hit = memo[("window", act, skip)] = (lo, hi, lag)
        return hit

    def _dist(self, x: int, keep: BoolArray) -> tuple[Dist, Dist]:
        """Per [event, candidate] (candidates of ``keep`` only, +inf elsewhere), the shortest path
        to ``x`` and from ``x`` in the candidate's D-tightened network over the pending events
        (``_claim_edges``; ``paths.distances``, column by column, so the table's cache answers for
        any of the columns it holds)."""
        t = self.state.table
        cols = np.flatnonzero(keep)
        if not cols.size:
            return Dist(cols, np.zeros((t.n, 0)), t.K), Dist(cols, np.zeros((t.n, 0)), t.K)
        key = (self.settle, x, self.state.executed.tobytes())
        hit = t.dist_cache.get(key, cols)
        if hit is None:
            edges, ks = self._edges()
            hit = distances(x, ~self.state.executed, cols if ks is None else ks[cols], edges)
            t.dist_cache.put(key, t.K, cols, *hit)
        return Dist(cols, hit[0], t.K), Dist(cols, hit[1], t.K)

    def _edges(self) -> tuple[Edges, IntArray | None]:
        """The claim graph under D (``paths.Edges`` of the claim stacks) of the table this agent began
        on, and the candidates of the current table among its columns (None: the same table). Built
        once per table and D, shared by the promises of every dispatcher of the process as the stacks
        are; after a move onto a cut table it serves as it is, read on the kept columns (a cut table's
        stacks are its origin's, cut), so no move pays for another."""
        t, ks = self._graph_of
        hit = _EDGES.get(t, {}).get(self.settle)
        if hit is None:
            # not built on that table (no ``prepare``): built on the current one, which the stacks read
            t, ks = self._graph_of = (self.state.table, None)
            hit = _EDGES.setdefault(t, {}).setdefault(self.settle, Edges.of(t.n, t.K, self.windows._claim_stack))
        return hit, ks

    def _prepare_promises(self) -> None:
        """Before the epoch (``start``): the distances the first promises will ask for, into the table's cache.

        The epoch is always at 0 and nothing comes before it, so the first starts after it are
        known: an activity whose start is enabled then, alone or with one start of another agent
        at the same instant. The distances do not depend on when they come (only on what has been
        executed), so they are computed here, over a scratch state, for every candidate not doomed
        that may need them; and the claim graph every later distance reads (``_edges``) is built.
        """
        t = self.state.table
        if not t.K:
            return
        self._edges()  # the claim graph the distances read, whenever they are asked for
        if self.state.executed.any():
            return
        e, lt = self.windows._d_base()
        ok = ~(e > lt + TIME_EPS).any(axis=0)
        state = ExecutionState(t, replace(self.state.config, reroot=0.0))
        scratch = RobotPromises(state, SettleWindows(state))
        state.executed[t.epoch] = True
        firsts = {}
        for act in range(len(t.activities)):
            s = int(t.start_ev[act])
            if s != t.epoch:
                m = ok & state.enabled(s, t.partners[s])
                if m.any():
                    firsts[act] = m
        after = state.executed.copy()
        pairs: list[tuple[int, int, BoolArray]] = []
        for a, b in itertools.combinations(sorted(firsts), 2):
            m = firsts[a] & firsts[b] & (t.perf_k[a] != t.perf_k[b])
            if m.any():
                pairs.append((a, b, m))
        if 2 * len(pairs) + len(firsts) > t.dist_cache.limit:
            pairs = []  # more than the cache holds: the single starts alone
        for a, b, m in pairs:  # the single starts last: the cache drops its oldest entries first
            state.executed = after.copy()
            state.executed[[t.start_ev[a], t.start_ev[b]]] = True
            for act in (a, b):
                scratch._dist(int(t.end_ev[act]), m)
        for act, m in firsts.items():
            state.executed = after.copy()
            state.executed[t.start_ev[act]] = True
            scratch._dist(int(t.end_ev[act]), m)

    def _command_robots(self, events: Sequence[int], mine: Sequence[int], time: float, out: Output) -> None:
        """After ``events`` executed at ``time``: promises for the activities they start (any agent's),
        done with those they end, and the commands to my robot for ``mine`` (my events among them)."""
        drain(self._command_robots_steps(events, mine, time, out))

    def _command_robots_steps(self, events: Sequence[int], mine: Sequence[int], time: float, out: Output) -> Steps[None]:
        """``_command_robots`` in steps (``slices``): the D-aware update the first promise reads, then
        a promise a step."""
        t = self.state.table
        # every agent keeps every robot's promise: computed here, alike, from the same history
        ends = {int(t.act_of_event[x]) for x in events if t.is_end[x]}
        for act in ends:
            self.finish.pop(act, None)
            self._pdist.pop(act, None)
        self._changed()
        for act in sorted({int(t.act_of_event[x]) for x in events if t.is_start[x]} - ends):
            if self.windows.behind():
                # the first thing a promise reads (``_witnesses``): the same update, a call of its own
                yield ALONE
                yield from self.windows.d_bounds_steps()
                yield None
            yield from self._promise_steps(act, time)
            yield None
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
                lo, hi = self.finish.get(act, (time, time))
                out.commands.append(StartActivity(t.activities[act], time, lo, hi))

    def _alive_changed(self) -> None:
        """Candidates were dropped (``ExecutionState._set_alive``): the witnesses are to be found anew."""
        self._changed()

    def _moved(self, sub: CandidateTable, cols: IntArray) -> None:
        """The state moved onto ``sub``, the table of the candidates ``cols``: cut to those columns."""
        self._pdist = {j: p.cut(cols) for j, p in self._pdist.items()}
        t, ks = self._graph_of
        self._graph_of = (t, cols if ks is None else ks[cols])
        self._changed()
