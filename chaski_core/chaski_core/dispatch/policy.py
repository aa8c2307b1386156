"""The policy: which group this agent claims, and when.

Each agent executes as early as the D-aware windows allow; the options it considers are the
groups it could claim (``options``), each at its earliest time and scored by the candidates it
keeps, filtered by the grant rule's own test so it claims nothing it expects to be rejected.
A group that cannot wait one more claim round goes first (``_urgent``), and when several do,
each agent takes its part of the first witness, so the choices of all fit; otherwise the pluggable
``Policy`` picks (default ``keep_most_candidates``; both, with ``Option``, are in ``common``, which
the configuration carrying the policy needs). A claim carries what rides along at no cost
(``_batch``). The part ``ClaimChoice`` keeps no state of its own: it reads the execution state,
the D-aware windows, the promises' test and the claims in flight, and sends its claims through
the claims' queue (``_add_pending``). Before the epoch (``_prepare``) it computes what the first
calls read, none of which needs a time; an option's candidates and bounds are kept in the
promises' memo (``_bounds_of``) until the state or the promises change.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..protocol import Claim
from .claims import ClaimRules
from .common import TIME_EPS, BoolArray, FloatArray, Option, Output
from .promises import RobotPromises
from .settle import SettleWindows
from .slices import ALONE, Steps, drain
from .state import ExecutionState

__all__ = ["ClaimChoice"]


class ClaimChoice:
    """This agent's own choices: its options, the policy's pick, its claims. Keeps no state of its
    own; reads every other part (the state, the D-aware windows, the promises' test, the claims)."""

    def __init__(self, state: ExecutionState, windows: SettleWindows, promises: RobotPromises, claims: ClaimRules) -> None:
        self.state = state
        self.windows = windows
        self.promises = promises
        self.claims = claims
        self.config = state.config
        self.agent = state.config.agent
        self.me = state.me
        self.settle = state.config.settle  # D

    def _prepare(self) -> None:
        """Before the epoch (``Dispatcher.prepare``): what the first calls read while nothing is executed,
        computed now, as none of it needs a time: the windows and enabled candidates (``ExecutionState``),
        the D-aware windows then, and every option's candidates and bounds (``_bounds_of``)."""
        if self.state.executed.any() or not self.state.table.K:
            return
        self.state._prepare_now()
        self.windows.d_bounds()
        self.options(-math.inf)  # the options of any time: only their bounds are kept, in ``_bounds_of``

    def options(self, now: float) -> list[Option]:
        """Groups this agent could claim, each at the earliest time its windows allow from ``now + D``."""
        return drain(self._options_steps(now))

    def _options_steps(self, now: float) -> Steps[list[Option]]:
        """``options`` in steps (``slices``): a step per frontier event it has groups for."""
        t = self.state.table
        found: dict[tuple[int, ...], Option] = {}
        earliest = now + self.settle
        for x in self.state.frontier():
            if t.is_end[x] and not self.claims.ready[x] and int(t.start_ev[t.act_of_event[x]]) not in t.partners[x]:
                continue
            m = self.state.alive & self.state.enabled(x, t.partners[x]) & self.state.performer_ok(x, self.me)
            if not m.any():
                continue
            for members, k0 in self.groups_of(x, m):
                key = self._option_key(members, k0)
                if key is not None and self.windows.behind() and ("option", *key) not in self.promises._memo():
                    # the first thing the option reads (``_bounds_of``): the same update, a call of its own
                    yield ALONE
                    yield from self.windows.d_bounds_steps()
                    yield None
                # my robot's end reported while work was left is claimed D after the report came,
                # as it would have been then (``slices``): the notice is D less that wait
                came = self.claims.waited.get(x)
                start = earliest if came is None else max(now, min(earliest, came + self.settle))
                option = None if key is None else self._option(key, start)
                if option is not None and option.events not in found:
                    found[option.events] = option
            yield None
        return list(found.values())

    def groups_of(self, x: int, mask: BoolArray) -> list[tuple[list[int], int]]:
        """The distinct ways (members and their performers) ``x`` is grouped in the candidates of ``mask``.

        Each comes with one candidate that has it.
        """
        t = self.state.table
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

    def _option(self, key: tuple[tuple[int, ...], tuple[int, ...], int], earliest: float) -> Option | None:
        """The group of ``key`` (``_option_key``): earliest time from ``earliest`` and score."""
        t = self.state.table
        members = key[0]
        m, lo, hi = self._bounds_of(*key)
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
        return Option(tuple(members), tuple(t.agents[p] for p in key[1]), tau, score)

    def _option_key(self, members: list[int], k0: int) -> tuple[tuple[int, ...], tuple[int, ...], int] | None:
        """The group ``members`` as grouped in candidate ``k0`` (events, performers, group), as
        ``_bounds_of`` takes it; None if it cannot be claimed now (an end waiting for its robot, a
        performer lost)."""
        t = self.state.table
        if any(self._waits_for_robot(y, members) for y in members):
            return None
        perf = [self._performer(y, k0) for y in members]
        if any(t.agents[p] in self.claims.lost for p in perf):
            return None
        return tuple(members), tuple(perf), int(t.group[members[0], k0])

    def _bounds_of(self, members: tuple[int, ...], perf: tuple[int, ...], g: int) -> tuple[BoolArray, FloatArray, FloatArray]:
        """The candidates that allow the group ``members`` (performed by ``perf``, grouped as ``g``) and
        per candidate the earliest and latest time it may be claimed, whenever: kept until the state
        or the promises change (``RobotPromises._memo``), for the calls that find nothing changed."""
        memo = self.promises._memo()
        key = ("option", members, perf, g)
        hit: tuple[BoolArray, FloatArray, FloatArray] | None = memo.get(key)
        if hit is not None:
            return hit
        t = self.state.table
        d_lo, d_hi, doomed = self.windows.d_bounds()
        self.state.spend(2 * len(members))
        # candidates no claim sequence can finish are no reason to choose anything, unless
        # nothing else is left (then the run fails on the first missed deadline, as it must)
        m = self.state.alive & ~doomed if (self.state.alive & ~doomed).any() else self.state.alive.copy()
        lo = np.full(t.K, -np.inf)
        hi = np.full(t.K, np.inf)
        for y, p in zip(members, perf, strict=True):
            others = [z for z in members if z != y]
            lb, ub = d_lo[y], d_hi[y]
            m &= self.state.performer_ok(y, p) & self.state.enabled(y, others)
            m &= (t.gsize[y] == len(members)) & (t.group[y] == g)
            np.maximum(lo, lb, out=lo)
            np.minimum(hi, ub, out=hi)
        room = self.promises._room(members)
        if room is not None:  # the claims that would be granted: those that keep every promise
            w, a, b = room
            m &= w
            np.maximum(lo, a, out=lo)
            np.minimum(hi, b, out=hi)
        memo[key] = (m, lo, hi)
        return m, lo, hi

    def _waits_for_robot(self, x: int, members: Sequence[int]) -> bool:
        """An activity's end waits for its robot to be done, unless the activity is instantaneous here."""
        t = self.state.table
        return bool(t.is_end[x]) and not self.claims.ready[x] and int(t.start_ev[t.act_of_event[x]]) not in members

    def _performer(self, x: int, k: int) -> int:
        act = int(self.state.table.act_of_event[x])
        return self.me if act < 0 else int(self.state.table.perf_k[act, k])

    def _batch(self, choice: Option, busy: set[int]) -> tuple[list[int], list[int]]:
        """The chosen group, extended by what can ride along at the same instant at no cost:
        free events (milestones) and my instantaneous activities that it enables, as long as
        some candidate allows them all. Each claim costs a settle interval; this saves one per
        event a chain of zero-length steps would otherwise need.
        """
        t = self.state.table
        events = list(choice.events)
        performers = [t.rank[p] for p in choice.performers]
        grew = True
        while grew:
            grew = False
            # not only the frontier: an event the batch itself enables (a milestone right
            # after the end being claimed) rides along too, or it would need a claim of its own
            for x in np.flatnonzero(~self.state.executed).tolist():
                if x in events or x in busy or not (self.state.executed[t.s_pred[x]] | np.isin(t.s_pred[x], events)).all():
                    continue
                act = int(t.act_of_event[x])
                if act >= 0 and not (t.is_start[x] and int(t.end_ev[act]) in t.partners[x]):
                    continue  # only free events and instantaneous activities ride along
                unit = [x] if act < 0 else [x, int(t.end_ev[act])]
                trial = events + [y for y in unit if y not in events]
                perf = performers + [self.me] * (len(trial) - len(events))
                if self.promises.grantable(trial, perf, choice.time).any():
                    events, performers = trial, perf
                    grew = True
        return events, performers

    def _urgent(self, o: Option, m: BoolArray) -> bool:
        """Whether every candidate that allows ``o`` at its time (``m``, its ``_support``) needs it
        claimed now: a claim sent later (one settle interval after this one is settled) would come
        after its D-aware deadline."""
        t = self.state.table
        _, d_hi, _ = self.windows.d_bounds()
        hi = np.full(t.K, np.inf)
        for x in o.events:
            np.minimum(hi, d_hi[x], out=hi)
        return bool(m.any()) and float(hi[m].max()) < o.time + self.settle - TIME_EPS

    def _pressed(self, now: float) -> bool:
        """Whether some live candidate, not doomed, has a frontier event that a claim of the next
        round (sent one settle interval from now) could no longer give its time: this round is its
        last. The soonest such deadline is kept per state (``promises._memo``): no time in it."""
        memo = self.promises._memo()
        soonest = memo.get("soonest D-aware deadline")
        if soonest is None:
            _, d_hi, doomed = self.windows.d_bounds()
            live = self.state.alive & ~doomed
            frontier = self.state.frontier() if live.any() else []
            soonest = min((float(d_hi[x][live].min()) for x in frontier), default=np.inf)
            memo["soonest D-aware deadline"] = soonest
        return bool(soonest < now + 2 * self.settle - TIME_EPS)

    def _due_in(self, o: Option, k: int) -> bool:
        """Whether candidate ``k`` needs ``o`` claimed now (its D-aware deadline for an event of
        ``o`` comes before a claim of the next round)."""
        _, d_hi, _ = self.windows.d_bounds()
        return any(float(d_hi[x, k]) < o.time + self.settle - TIME_EPS for x in o.events)

    def _holds_back(self, o: Option, k: int) -> bool:
        """Whether claiming ``o`` at its time keeps me from my part of candidate ``k``, which does not
        allow ``o`` then: an event of ``o`` that ``k`` gives me is busy with this claim until it is
        settled, and a claim sent then comes after ``k``'s D-aware deadline for it.

        tight-milestones-m2-a3-s1039-slack0 (stress of 2026-12-25): two schedules at their last
        round, right's P2_3 first (the first witness) or P2_1 first; left's P2_2 must start at the
        deadline in the first, anywhere up to it in the other. Left claimed P2_2's start for the
        other's earlier time, urgent there; right's P2_3, granted first, left only the first, whose
        time for P2_2 came while left's claim still waited, to be rejected."""
        _, d_hi, _ = self.windows.d_bounds()  # ``_due_in``, for my events of ``o`` alone
        return any(self._performer(x, k) == self.me and float(d_hi[x, k]) < o.time + self.settle - TIME_EPS for x in o.events)

    def _against_last_round(self, o: Option, m: BoolArray, k: int, now: float) -> bool:
        """Whether ``o`` (which candidate ``k`` does not allow; ``m``: its ``_support``) fits no
        candidate beside the events that ``k`` has claimed now, where it is at its last round: peers
        claim them this round (a claim of the next could no longer give them their time), and ``o``,
        granted first, would take ``k`` away for a schedule whose part of a peer nobody claims.

        concurrent-p2-a2-s1931-slack2 (plans 1900-1983 at seed 77): left's C2a at 7.7825, urgent
        in one schedule, and right's task1 at that instant for the first witness; C2a won, and
        right's C2b, due then in the schedule left, had not been claimed. Where some candidate
        allows both (milestones-m3-a2-s2049: right's P3_1 beside left's P3_2, due in the first
        witness), the option stays: that schedule's own last round."""
        d_lo, d_hi, _ = self.windows.d_bounds()
        due = [x for x in self.state.frontier() if x not in o.events and float(d_hi[x, k]) < now + 2 * self.settle - TIME_EPS]
        if not due:
            return False
        for x in due:
            at = max(o.time, float(d_lo[x, k]))  # its claim this round: not before o's, nor before k allows it
            m = m & self.state.performer_ok(x, self._performer(x, k)) & (d_lo[x] <= at + TIME_EPS) & (at <= d_hi[x] + TIME_EPS)
        return not bool(m.any())

    def _first_witness(self) -> int | None:
        """The first live witness not doomed, in the table's order (None: there is none)."""
        _, _, doomed = self.windows.d_bounds()
        ks = np.flatnonzero(self.promises._witnesses() & ~doomed)
        return int(ks[0]) if ks.size else None

    def _theirs_now(self, urgent: Sequence[Option], k0: int) -> list[Option]:
        """The urgent options with an event the first witness gives another agent at this round,
        where that agent's own option for them is urgent as well (every candidate giving it to that
        agent needs it claimed now): that agent turns to it, as this one would. ``k0``: the first
        witness (``_first_witness``)."""
        t = self.state.table
        _, d_hi, doomed = self.windows.d_bounds()
        live = self.state.alive & ~doomed
        out = []
        for o in urgent:
            for x, p in zip(o.events, o.performers, strict=True):
                act = int(t.act_of_event[x])
                if act < 0 or int(t.perf_k[act, k0]) == t.rank[p]:
                    continue  # the option gives x to the agent that schedule gives it to (a hand-over, say)
                if not d_hi[x, k0] < o.time + self.config.settle - TIME_EPS:
                    continue  # not due now in that schedule
                theirs = live & (t.perf_k[act] == t.perf_k[act, k0])
                if float(d_hi[x][theirs].max()) < o.time + self.config.settle - TIME_EPS:
                    out.append(o)
                    break
        return out

    def _support(self, o: Option) -> BoolArray:
        """The live candidates, not doomed and witnesses of the promises, that allow ``o`` at its time:
        those the grant rule would find (``batch_mask``: performers, enablement, windows, and the
        whole of each group the candidate forces to one instant), inside their D-aware windows.

        A candidate that holds an event of ``o`` at one instant with an event ``o`` lacks does not
        allow it (milestones-m2-a3-s805: right's end of P2_2 alone, counted as fitting the one
        schedule where P2_3's start came with it, was claimed instead of the two, and P2_3 lost its
        last instant)."""
        t = self.state.table
        d_lo, d_hi, doomed = self.windows.d_bounds()
        m = self.state.batch_mask(list(o.events), [t.rank[p] for p in o.performers], o.time) & ~doomed
        room = self.promises._room(o.events)
        if room is not None:
            w, a, b = room
            m &= w & (a <= o.time + TIME_EPS) & (o.time <= b + TIME_EPS)
        for x in o.events:
            m &= (d_lo[x] <= o.time + TIME_EPS) & (o.time <= d_hi[x] + TIME_EPS)
        return m

    def _starts_mine(self, events: Sequence[int], performers: Sequence[str]) -> bool:
        return any(self.state.table.is_start[x] and p == self.agent for x, p in zip(events, performers, strict=True))

    def _repeat_epoch_claim(self, now: float, out: Output, later: list[float]) -> None:
        """Send my epoch claim again at -D, where it was made earlier: an agent that joined since
        (a restart before the epoch) hears every claim for the epoch, as it would have when all
        were made at -D, and resolves the same ones. Peers that have it drop the repeat as a
        duplicate."""
        claim = self.claims.epoch_repeat
        if claim is None or self.state.executed[self.state.table.epoch]:
            return
        if now >= -self.settle - TIME_EPS:
            self.claims.epoch_repeat = None
            out.messages.append(claim)
        else:
            later.append(-self.settle)

    def _decide(self, now: float, out: Output) -> None:
        """Claim what the policy picks among the groups claimable now: disjoint groups, and at
        most one that starts an activity of mine (my robot does one thing at a time)."""
        drain(self._decide_steps(now, out))

    def _decide_steps(self, now: float, out: Output) -> Steps[None]:
        """``_decide`` in steps (``slices``): the options a step per frontier event, then a claim a step."""
        t = self.state.table
        opts = yield from self._options_steps(now)
        self.claims.waited.clear()  # claimed from when the report came in this choice alone
        # a claim of mine for an event executed since is rejected by every agent (``batch_mask``):
        # it holds my robot back from nothing (tight-milestones s2539: right's late claim for the
        # start left took kept it from its part of the schedule left's promise rested on)
        held = [c for c in self.claims.my_claims if not any(self.state.executed[t.index[e]] for e in c.events)]
        busy = {x for c in held for x in (t.index[e] for e in c.events)}
        starting = any(self._starts_mine([t.index[e] for e in c.events], c.performers) for c in held)
        # the epoch is claimed at once: its time is 0 whatever happens before it, so waiting for
        # -D teaches nothing, and a claim already sent survives this agent's wake-up coming late
        due = [o for o in opts if o.time <= now + self.settle + TIME_EPS or t.epoch in o.events]
        ready_now = [o for o in due if not busy & set(o.events)]
        later = [o.time - self.settle for o in opts if o not in due]
        self._repeat_epoch_claim(now, out, later)
        if later:
            out.wake_at = min(later)
        while ready_now:
            allowed = [o for o in ready_now if not (starting and self._starts_mine(o.events, o.performers))]
            # a group that cannot wait for one more claim round goes first: peers see the same
            # windows, so all of them turn to it, and whoever loses it still has the others
            support = {o.events: self._support(o) for o in allowed}  # read by the urgency and the first witness
            urgent = [o for o in allowed if self._urgent(o, support[o.events])]
            # no round left to lose a race in: every agent takes its part of one schedule, the
            # first witness (in the table's order, which re-rooting keeps); peers hold the same
            # state, so their choices fit together. Every agent sees whether some candidate is at
            # its last round, and then none claims what that schedule does not allow at its time:
            # a claim that fits another schedule, granted first, would take the witness away while
            # a peer's part of it is on its way (tight-milestones seed 647, stress 2026-12-24)
            k0 = self._first_witness() if urgent or self._pressed(now) else None
            if k0 is not None:
                fit = [o for o in allowed if support[o.events][k0]]
                # its part of that schedule first (what it needs now); an urgent option it does
                # not allow stays, where that schedule needs nothing of mine now (another one's
                # last round: it may be a promise's only witness left), unless no schedule allows it
                # beside what that one has peers claim now (``_against_last_round``)
                mine = [o for o in fit if o in urgent or self._due_in(o, k0)]
                urgent = mine or [o for o in urgent if not self._against_last_round(o, support[o.events], k0, now)]
                # but not one that holds back my part of that schedule: an event claimed is mine
                # to claim again only once this claim is settled, a round later
                urgent = [o for o in urgent if o in fit or not self._holds_back(o, k0)]
                allowed = fit + [o for o in urgent if o not in fit]
                # a group of mine that the first witness has another agent claim now, where that
                # agent sees it as urgent too, is left to it: claimed by both, one loses the race and
                # the schedule that took the other had no round left for what that agent then lacks
                theirs = self._theirs_now(urgent, k0)
                if theirs:
                    urgent = [o for o in urgent if o not in theirs]
                    allowed = [o for o in allowed if o not in theirs]
            choice = self.config.policy(urgent or allowed)
            if choice is None:
                return
            events, performers = self._batch(choice, busy)
            self.claims.seq += 1
            claim = Claim(
                self.agent,
                t.plan_hash,
                self.claims.seq,
                choice.time,
                tuple(t.events[x] for x in events),
                tuple(t.agents[p] for p in performers),
                choice.score,
            )
            busy |= set(events)
            if t.epoch in events and now < -self.settle - TIME_EPS:  # made at -D or later: nobody missed it
                self.claims.epoch_repeat = claim
            self.claims.my_claims.append(claim)
            self.state.stats.claims_sent += 1
            self.claims._add_pending(claim)
            out.messages.append(claim)
            starting = starting or self._starts_mine(choice.events, choice.performers)
            ready_now = [o for o in allowed if not busy & set(o.events)]
            yield None
