"""Claims and the settle rule: how every agent ends with the same history.

An agent broadcasts a claim at least D before its time; at that time every agent holds every
claim for it and resolves them in one order (``_resolve``); a claim is granted iff some
candidate allows it and the promises stay kept (``grantable``), and a granted claim carries the
milestones it completes (``_ride_along``) and is an execution everywhere at once (``_execute``).
The part ``ClaimRules`` owns the claims in flight and what peers said (their Ready messages,
when each was last heard, who is lost), the message intake (``_admissible``, ``_take``: foreign,
malformed and duplicate messages are counted and dropped), a restarted agent's recovered history
(``_recovered_steps``), the performers' Execution messages and their reconciliation
(``_on_execution``), heartbeats and agent loss (``_watch_peers``, ``_apply_loss``: of two loss
claims that cross, the first in the common order stands and the other is void, so a team never
splits into two that each go on without the other; a loss claim is void too where the agent it
names executed work claimed after the claim was made, ``refuting_execution``). It reads the
execution state, which it changes only through its calls (``_apply``, ``_set_alive``), and the
promises, which grant (``grantable``) and command the robots (``_command_robots``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..protocol import Claim, Execution, Heartbeat, LossClaim, Ready
from .common import TIME_EPS, BoolArray, Output
from .promises import RobotPromises
from .slices import ALONE, Steps, drain
from .state import ExecutionState

__all__ = ["ClaimRules", "refuting_execution"]

_Pending = tuple[tuple[Any, ...], Claim | LossClaim]


def refuting_execution(claim: LossClaim, history: Mapping[str, tuple[float, str]], settle: float) -> tuple[str, float] | None:
    """An event the agent ``claim`` names as lost performed after the claim was made, if any.

    A loss claim for time T was made at T - D, when its sender had not heard the named agent for
    a loss timeout. An execution by that agent in (T - D, T) comes from a claim sent after
    T - 2 D: a message that was on its way, or waiting behind a paused process, when the sender
    gave up (two machines stalled together and resumed a few milliseconds apart). The agent was not
    silent, and it holds work the team granted it, so the loss claim is void. Every agent holds
    every execution before T when it resolves the claim, so every agent decides alike.
    """
    hits = [
        (when, event)
        for event, (when, agent) in history.items()
        if agent == claim.lost and claim.time - settle + TIME_EPS < when < claim.time - TIME_EPS
    ]
    if not hits:
        return None
    when, event = min(hits)
    return event, when


class ClaimRules:
    """The claims in flight, the settle rule that resolves them, and what peers say; over the
    execution state and the promises (``promises``: the grant rule and the robot commands)."""

    def __init__(self, state: ExecutionState, promises: RobotPromises) -> None:
        self.state = state
        self.promises = promises
        self.config = state.config
        self.agent = state.config.agent
        self.me = state.me
        self.settle = state.config.settle  # D
        self.ready = np.zeros(state.table.n, dtype=bool)
        #: my robot's ends reported done while work was left, and when the report came: the next
        #: choice claims them from then (``ClaimChoice._decide_steps``), then forgets them
        self.waited: dict[int, float] = {}
        self.lost: set[str] = set()
        self.pending: list[_Pending] = []
        self.seen: set[tuple[str, int]] = set()
        self.last_heard: dict[str, float] = {}
        self.loss_claimed: set[str] = set()
        self.declared_lost: tuple[str, float] | None = None  # (by whom, when) if the team declared me lost
        self.lost_by: dict[str, tuple[float, int]] = {}  # per lost agent, the claim that stood: (time, claimer's rank)
        self.seq = 0
        # my epoch claim if made before -D, until it goes out again at -D (``_repeat_epoch_claim``)
        self.epoch_repeat: Claim | None = None
        self.my_claims: list[Claim] = []  # mine, not yet settled
        self.next_heartbeat = -math.inf
        self._resolved_through = -math.inf  # claims for times up to here are settled

    def _admissible(self, msg: object) -> bool:
        t = self.state.table
        if not isinstance(msg, (Claim, Execution, Ready, Heartbeat, LossClaim)):
            self.state.stats.malformed += 1
            self.state.log.append(f"dropped a message of unknown type {type(msg).__name__}")
            return False
        if msg.plan != t.plan_hash:
            self.state.stats.foreign += 1
            self.state.log.append(f"dropped a message from {msg.sender!r} for another plan ({msg.plan[:19]})")
            return False
        names_me = isinstance(msg, LossClaim) and msg.lost == self.agent  # heard even from a lost agent (``_take``)
        if msg.sender not in t.rank or msg.sender == self.agent or (msg.sender in self.lost and not names_me):
            self.state.stats.malformed += 1
            self.state.log.append(f"dropped a message from unknown, lost or own sender {msg.sender!r}")
            return False
        if not isinstance(msg.time, (int, float)) or not math.isfinite(msg.time):
            self.state.stats.malformed += 1
            return False
        bad = False
        if isinstance(msg, Claim):
            bad = (
                not msg.events
                or len(msg.events) != len(msg.performers)
                or any(e not in t.index for e in msg.events)
                or any(p not in t.rank for p in msg.performers)
                or len(set(msg.events)) != len(msg.events)
            )
        elif isinstance(msg, (Execution, Ready)):
            bad = msg.event not in t.index or (isinstance(msg, Execution) and msg.agent not in t.rank)
        elif isinstance(msg, LossClaim):
            bad = msg.lost not in t.rank
        if bad:
            self.state.stats.malformed += 1
            self.state.log.append(f"dropped a malformed {type(msg).__name__} from {msg.sender}")
        return not bad

    def robot_done(self, activity: str, now: float, out: Output) -> None:
        """My robot is done with ``activity``: its end may be claimed, and peers hear it (Ready)."""
        t = self.state.table
        i = t.act_index.get(activity)
        if i is None or self.promises.running != i:
            self.state.log.append(f"{now:.3f} robot reported {activity!r}, which it is not running; ignored")
            return
        x = int(t.end_ev[i])
        if not self.ready[x]:
            self.ready[x] = True
            out.messages.append(Ready(self.agent, t.plan_hash, t.events[x], now))

    def take_input(self, kind: str, payload: Any, now: float, out: Output) -> bool:
        """An input that waited behind work (``slices``): a peer's message (``kind`` "message", False
        if dropped) or my robot's report ("robot done"), taken as it would have been when it came."""
        if kind == "message":
            return self._take(payload, now)
        # as when it came: the end is claimed from then (``ClaimChoice._options_steps``), not from
        # the call that got to it (three-k3-h0-s3 with calls that take plan time: a robot done at
        # its window's very end waited behind a tick's slices, and its end's claim came too late)
        activity, came = payload
        self.robot_done(activity, came, out)
        i = self.state.table.act_index.get(activity)
        if i is not None and came < now:
            self.waited[int(self.state.table.end_ev[i])] = came
        return True

    def _take(self, msg: object, now: float) -> bool:
        """Take in one peer's message without ticking; False if it was dropped as inadmissible."""
        if not self._admissible(msg):
            return False
        assert isinstance(msg, (Claim, Execution, Ready, Heartbeat, LossClaim))
        self.last_heard[msg.sender] = max(self.last_heard.get(msg.sender, now), now)
        if isinstance(msg, (Claim, LossClaim)):
            if (msg.sender, msg.seq) in self.seen:
                self.state.stats.duplicates += 1
            elif (
                isinstance(msg, LossClaim)
                and msg.lost == self.agent
                and (msg.sender in self.lost or msg.time <= self._resolved_through + TIME_EPS)
            ):
                self.seen.add((msg.sender, msg.seq))
                self._own_loss_heard_late(msg, now)
            elif msg.time <= self._resolved_through + TIME_EPS:
                self.state.stats.late_claims += 1
                self.state.log.append(f"{now:.3f} late claim from {msg.sender} for {msg.time:.3f} dropped")
            else:
                self.seen.add((msg.sender, msg.seq))
                self._add_pending(msg)
        elif isinstance(msg, Ready):
            x = self.state.table.index[msg.event]
            if self.ready[x]:
                self.state.stats.duplicates += 1
            self.ready[x] = True
        elif isinstance(msg, Execution):
            self._on_execution(msg, now)
        return True

    def _recovered_steps(
        self, history: Sequence[Execution | LossClaim], through: float
    ) -> list[tuple[float, LossClaim | list[Execution]]] | None:
        """The history in resolution order: by time, loss claims first, one step per instant."""
        t = self.state.table
        unique: dict[str, Execution] = {}
        losses: dict[tuple[str, int], LossClaim] = {}
        for msg in history:
            ok = isinstance(msg, (Execution, LossClaim)) and msg.plan == t.plan_hash
            ok = ok and isinstance(msg.time, (int, float)) and math.isfinite(msg.time)
            if isinstance(msg, Execution):
                ok = ok and msg.event in t.index and msg.agent in t.rank
            elif isinstance(msg, LossClaim):
                ok = ok and msg.lost in t.rank
            if not ok:
                self.state._fail(f"the recovered history holds a message it cannot apply: {msg!r}")
                return None
            if msg.time > through + TIME_EPS:
                continue
            if isinstance(msg, LossClaim):
                losses.setdefault((msg.sender, msg.seq), msg)  # every live peer relays it
                continue
            # every live peer relays the whole history: the same execution comes many times
            seen = unique.setdefault(msg.event, msg)
            if abs(seen.time - msg.time) > TIME_EPS or seen.agent != msg.agent:
                self.state._fail(f"the recovered history disagrees on {msg.event}: {seen!r} and {msg!r}")
                return None
        steps: list[tuple[float, LossClaim | list[Execution]]] = []
        gone: set[str] = set()
        heard = {e: (m.time, m.agent) for e, m in unique.items()}
        for loss in sorted(losses.values(), key=lambda m: (m.time, t.rank[m.sender])):
            # as ``_apply_loss`` resolves them: the first claim of a loss counts, and a claim by
            # an agent already declared lost, or refuted by its own later work, is void
            if loss.lost in gone or loss.sender in gone:
                continue
            if refuting_execution(loss, heard, self.settle):
                continue
            gone.add(loss.lost)
            steps.append((loss.time, loss))
        for msg in sorted(unique.values(), key=lambda m: m.time):
            last = steps[-1] if steps else None
            if last is not None and isinstance(last[1], list) and abs(last[0] - msg.time) <= TIME_EPS:
                last[1].append(msg)
            else:
                steps.append((msg.time, [msg]))
        # loss claims first at one instant, as ``_resolve`` orders them
        steps.sort(key=lambda s: (s[0], 0 if isinstance(s[1], LossClaim) else 1))
        return steps

    def replay(self, history: Sequence[Execution | LossClaim], through: float) -> bool:
        """Apply the executions and loss claims of ``history`` for times up to ``through`` that this
        dispatcher has not applied yet, in time order, as peers apply a missed claim and a loss
        claim (``Dispatcher.resume``; ``grow``, which brings a successor on a larger table to the
        history of the dispatcher it takes over from). Nothing goes out: the commands were given and the
        messages sent when they happened. False, with the failure set, where the history holds what
        cannot be applied."""
        steps = self._recovered_steps(history, through)
        if steps is None:
            return False
        self._resolved_through = max(self._resolved_through, through)
        for when, batch in steps:
            t = self.state.table  # re-rooting may move it between steps; names and ranks stay
            if isinstance(batch, LossClaim):
                if batch.lost not in self.lost:
                    self._apply_loss(batch, Output())
                continue
            fresh = [m for m in batch if not self.state.executed[t.index[m.event]]]
            if not fresh:
                continue
            events = [t.index[m.event] for m in fresh]
            performers = [t.rank[m.agent] for m in fresh]
            mask = self.state.batch_mask(events, performers, when)
            if not mask.any():
                self.state._fail(f"the recovered history cannot be applied at {when:.3f} ({', '.join(m.event for m in batch)})")
                return False
            self.state.stats.executions_from_peers += len(events)
            self._execute(events, performers, when, mask, Output())
        return True

    def _add_pending(self, claim: Claim | LossClaim) -> None:
        if isinstance(claim, LossClaim):
            key: tuple[Any, ...] = (claim.time, 0, 0, self.state.table.rank[claim.sender], (claim.lost,))
        else:
            key = (claim.time, 1, -claim.score, self.state.table.rank[claim.sender], claim.events)
        self.pending.append((key, claim))

    def _resolve(self, now: float, out: Output) -> None:
        drain(self._resolve_steps(now, out))

    def _resolve_steps(self, now: float, out: Output) -> Steps[None]:
        """The claims due by ``now``, resolved in the common order, in steps (``slices``)."""
        due = sorted((p for p in self.pending if p[0][0] <= now + TIME_EPS), key=lambda p: p[0])
        if not due:
            return
        self.pending = [p for p in self.pending if p[0][0] > now + TIME_EPS]
        for i, (_, claim) in enumerate(due):
            if self.state.failure is not None or self.state.done:
                break
            # the claims of this instant still to be resolved: a promise made now leaves them room
            self.promises.queued = [c for _, c in due[i + 1 :] if isinstance(c, Claim) and abs(c.time - claim.time) <= TIME_EPS]
            self._resolved_through = max(self._resolved_through, claim.time)
            if isinstance(claim, LossClaim):
                self._apply_loss(claim, out)
                yield None
            else:
                yield from self._grant_or_reject_steps(claim, out)
        self.promises.queued = []

    def _grant_or_reject(self, claim: Claim, out: Output) -> None:
        drain(self._grant_or_reject_steps(claim, out))

    def _grant_or_reject_steps(self, claim: Claim, out: Output) -> Steps[None]:
        """One claim resolved (granted and executed, or rejected), in steps (``slices``)."""
        t = self.state.table
        mine = claim in self.my_claims
        if mine:
            self.my_claims.remove(claim)
        events = [t.index[e] for e in claim.events]
        performers = [t.rank[p] for p in claim.performers]
        valid = claim.sender in claim.performers and not any(p in self.lost for p in claim.performers)
        valid = valid and all(
            t.act_of_event[x] >= 0 or p == t.rank[claim.sender] for x, p in zip(events, performers, strict=True)
        )
        if valid and t.epoch in events:
            valid = abs(claim.time) <= TIME_EPS
        mask = np.zeros(t.K, dtype=bool)
        if valid:
            self.state._kill_overdue(claim.time)
            if self.state.failure is not None:
                return
            yield None
            mask = self.state.batch_mask(events, performers, claim.time)
            if mask.any() and self.promises.windows.behind() and self.promises.room_reads_bounds(events):
                # the first thing the grant rule reads: the same update, a call of its own
                yield ALONE
                yield from self.promises.windows.d_bounds_steps()
                yield None
            mask = self.promises.keep_promises(events, claim.time, mask)
            yield None
        if not mask.any():
            self.state.stats.claims_rejected += 1
            if mine:
                self.state.log.append(f"{claim.time:.3f} my claim for {', '.join(claim.events)} was not granted")
            return
        self.state.stats.claims_granted += 1
        events, performers, mask = self._ride_along(events, performers, claim.time, t.rank[claim.sender], mask)
        yield from self._execute_steps(events, performers, claim.time, mask, out)

    def _ride_along(
        self, events: list[int], performers: list[int], time: float, sender: int, mask: BoolArray
    ) -> tuple[list[int], list[int], BoolArray]:
        """A granted claim carries every milestone it completes: a free event whose predecessors are
        now all executed or in the claim rides along (by the claimer) wherever the grant rule allows
        it at the claim's time, as every agent decides alike. So a milestone always rides in the
        claim of its last predecessor, even where that claim could not know it would be the last
        (claims of two agents for one instant): the D-aware windows count on no claim of its own."""
        t = self.state.table
        grew = True
        while grew:
            grew = False
            for x in np.flatnonzero(~self.state.executed & (t.act_of_event < 0)).tolist():
                if x in events or not (self.state.executed[t.s_pred[x]] | np.isin(t.s_pred[x], events)).all():
                    continue
                trial, perf = [*events, x], [*performers, sender]
                m = self.promises.grantable(trial, perf, time)
                if m.any():
                    events, performers, mask, grew = trial, perf, m, True
        return events, performers, mask

    def _execute(self, events: Sequence[int], performers: Sequence[int], time: float, mask: BoolArray, out: Output) -> None:
        """A granted claim (or a peer's execution): apply it, broadcast my executions, command my robot."""
        drain(self._execute_steps(events, performers, time, mask, out))

    def _execute_steps(
        self, events: Sequence[int], performers: Sequence[int], time: float, mask: BoolArray, out: Output
    ) -> Steps[None]:
        """``_execute`` in steps (``slices``): the execution, then the promises and commands."""
        self.state._apply(events, performers, time, mask)
        t = self.state.table
        mine = [x for x, p in zip(events, performers, strict=True) if p == self.me]
        for x in mine:
            out.messages.append(Execution(self.agent, t.plan_hash, t.events[x], time, self.agent))
        yield None
        yield from self.promises._command_robots_steps(events, mine, time, out)

    def _apply_loss(self, claim: LossClaim, out: Output) -> None:
        t = self.state.table
        if claim.lost in self.lost:
            return
        if claim.sender in self.lost:
            # crossing claims (agents that each went silent for the other, as a paused machine
            # does to a whole team): the first in the common order stands, and what its lost
            # agent claimed after it is void, at every agent alike
            self.state.log.append(
                f"{claim.time:.3f} {claim.sender}'s claim that {claim.lost} is lost is void: {claim.sender} was declared lost first"
            )
            return
        refuted = refuting_execution(claim, self.state.history(), self.settle)
        if refuted is not None:
            self.state.log.append(
                f"{claim.time:.3f} {claim.sender}'s claim that {claim.lost} is lost is void: {claim.lost} executed"
                f" {refuted[0]} at {refuted[1]:.3f}, claimed after {claim.sender} made its claim"
            )
            if claim.sender == self.agent:
                self.loss_claimed.discard(claim.lost)  # silent again for a loss timeout: claimed again
            return
        self.lost.add(claim.lost)
        self.lost_by[claim.lost] = (claim.time, t.rank[claim.sender])
        if claim.lost == self.agent:
            # the team goes on without me from this instant, whatever I would still do: so I stop
            # (the others drop my claims and my executions from now on)
            self._stop_declared_lost(
                claim, " (silent for longer than the loss timeout): it stops, and the team goes on without it"
            )
            return
        r = t.rank[claim.lost]
        needs = np.zeros(t.K, dtype=bool)
        unfinished = [i for i in range(len(t.activities)) if not self.state.executed[t.end_ev[i]]]
        for i in unfinished:
            needs |= t.perf_k[i] == r
        culprit = next((t.activities[i] for i in unfinished if (t.perf_k[i][self.state.alive] == r).all()), None)
        self.state.log.append(f"{claim.time:.3f} agent {claim.lost} declared lost (claimed by {claim.sender})")
        reason = f"agent {claim.lost} lost at {claim.time:.3f}: every remaining candidate needs it for unfinished work" + (
            f" (e.g. {culprit})" if culprit else ""
        )
        self.state._set_alive(self.state.alive & ~needs, reason)
        for j in [j for j in self.promises.finish if int(self.state.by[t.start_ev[j]]) == r]:
            del self.promises.finish[j], self.promises._pdist[j]  # its robot is gone with it
        self.promises._changed()

    def _own_loss_heard_late(self, claim: LossClaim, now: float) -> None:
        """A claim that I am lost, come after I resolved past its time or declared its sender lost.

        The settle assumption failed for it (it took longer than D). If it comes first in the
        common order, before whatever declared its sender lost here, then at the team it stood
        and mine was void: the team went on without me, so I stop at once (what I did since its
        time, the team did not see). Else it is void, as at every agent that heard it in time.
        """
        t = self.state.table
        self.state.stats.late_claims += 1
        if self.state.finished:
            self.state.log.append(f"{now:.3f} {claim.sender} claims I am lost at {claim.time:.3f}, after my run ended")
            return
        refuted = refuting_execution(claim, self.state.history(), self.settle)
        if refuted is not None:
            self.state.log.append(
                f"{now:.3f} {claim.sender}'s claim that I am lost at {claim.time:.3f} came late and is void:"
                f" I executed {refuted[0]} at {refuted[1]:.3f}, claimed after it was made"
            )
            return
        mine = self.lost_by.get(claim.sender)
        if mine is not None and mine < (claim.time, t.rank[claim.sender]):
            self.state.log.append(
                f"{now:.3f} {claim.sender}'s claim that I am lost at {claim.time:.3f} came late and is void:"
                f" {claim.sender} was declared lost first"
            )
            return
        self._stop_declared_lost(
            claim,
            f", heard only at {now:.3f} (later than the settle interval allows): it stops; what it did since then,"
            " the team did not see",
        )

    def _stop_declared_lost(self, claim: LossClaim, how: str) -> None:
        """The team declared me lost at the claim's time and goes on without me: I stop (``how`` ends the reason)."""
        self.lost.add(self.agent)
        self.declared_lost = (claim.sender, claim.time)
        self.state._fail(f"this agent was declared lost by {claim.sender} at {claim.time:.3f}{how}")

    def _on_execution(self, msg: Execution, now: float) -> None:
        t = self.state.table
        x = t.index[msg.event]
        if self.state.executed[x]:
            if abs(self.state.time[x] - msg.time) > TIME_EPS or t.agents[int(self.state.by[x])] != msg.agent:
                self.state.stats.divergences += 1
                self.state.log.append(f"{now:.3f} DIVERGENCE: {msg.sender} says {msg.event} at {msg.time:.3f} by {msg.agent}")
            else:
                self.state.stats.confirmations += 1
            return
        if msg.time > self._resolved_through + TIME_EPS:
            return  # its claim is still due here and will be resolved in order
        mask = self.state.batch_mask([x], [t.rank[msg.agent]], msg.time)
        if mask.any():
            self.state.stats.executions_from_peers += 1
            self.state.log.append(f"{now:.3f} applied {msg.event} from {msg.sender}'s execution (its claim was missed)")
            self._execute([x], [t.rank[msg.agent]], msg.time, mask, Output())
        else:
            self.state.stats.divergences += 1
            self.state.log.append(f"{now:.3f} DIVERGENCE: cannot apply {msg.event} at {msg.time:.3f} by {msg.agent}")

    def _watch_peers(self, now: float, out: Output) -> None:
        t = self.state.table
        if now >= self.next_heartbeat:
            out.messages.append(Heartbeat(self.agent, t.plan_hash, now))
            self.next_heartbeat = now + self.config.heartbeat
        for peer in t.agents:
            if peer == self.agent or peer in self.lost or peer in self.loss_claimed:
                continue
            if now - self.last_heard.get(peer, now) > self.config.loss_timeout:
                self.loss_claimed.add(peer)
                self.seq += 1
                claim = LossClaim(self.agent, t.plan_hash, self.seq, now + self.settle, peer)
                self._add_pending(claim)
                out.messages.append(claim)
