"""The Dispatcher: FAST-MAP-DISPATCH for one agent, the public face of the layers below.

A pure state machine: ``start``, ``on_message``, ``on_robot_done`` and ``tick`` take the time and
return an ``Output`` (messages, robot commands, the next wake-up); it never reads a clock. Each
call resolves the claims due, watches peers and deadlines, and decides what to claim next.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import ChaskiError
from ..protocol import Claim, Execution, LossClaim, Ready
from .common import TIME_EPS, Output
from .policy import ClaimChoice, Policy, keep_most_candidates
from .settle import all_doomed
from .table import CandidateTable

__all__ = ["Dispatcher"]


class Dispatcher(ClaimChoice):
    """FAST-MAP-DISPATCH for one agent. Call ``start``, then ``on_message``, ``on_robot_done`` and
    ``tick`` with the current time; act on the returned messages and commands; call ``tick``
    again no later than ``wake_at``.
    """

    def __init__(
        self,
        table: CandidateTable,
        agent: str,
        settle: float = 0.05,
        heartbeat: float = 0.5,
        loss_timeout: float = 2.0,
        policy: Policy = keep_most_candidates,
        reroot: float = 0.25,
    ) -> None:
        if agent not in table.rank:
            raise ChaskiError(f"agent {agent!r} is not in the plan's agents {list(table.agents)}")
        if settle < 100 * TIME_EPS or heartbeat <= 0 or loss_timeout <= heartbeat:
            # claims a hair apart must stay distinguishable from claims at the same time
            raise ChaskiError(f"need settle >= {100 * TIME_EPS:g} s, heartbeat > 0 and loss_timeout > heartbeat")
        super().__init__(table, agent, settle, heartbeat, loss_timeout, policy, reroot)
        self._begun = False  # by ``start`` or ``resume``, once

    def start(self, now: float) -> Output:
        """Begin dispatching at ``now`` (before the epoch, by at least the settle interval)."""
        self._begun = True
        for peer in self.table.agents:
            self.last_heard.setdefault(peer, now)
        base = self._d_base()  # the D-aware bounds after the epoch: computed before it, not during the run
        if self.table.K and all_doomed(base):
            works = self._largest_settle()
            reason = (
                f"no schedule leaves the settle interval D = {self.settle:g} s between the claims that depend on"
                " each other: every candidate is doomed before the epoch; "
                + (f"the largest D that works is about {works:.6g} s" if works else "not even the smallest D works")
            )
            self.failure = reason
            self.log.append(f"FAILED: {reason}")
        else:
            self._prepare_promises()  # the first promises' distances, before the epoch
        return self.tick(now)

    def resume(
        self,
        history: Sequence[Execution | LossClaim],
        through: float,
        now: float,
        seq_base: int,
        recent: Sequence[object] = (),
    ) -> Output:
        """Rejoin a running team at ``now`` after a restart, from the recovered ``history``.

        ``history`` must hold every execution and loss claim for times up to ``through`` (later
        ones are left out): they are applied in time order through the paths peers use for a
        missed claim and for a loss claim, every execution of one instant at once, so the state is
        the peers' (promises of activities started at one instant are computed after the whole
        instant: the Executions do not carry the claims' order). ``recent`` (the claims, executions,
        Ready and heartbeats heard since, for later times) is taken in before the first tick, so
        the claims due by ``now`` resolve in their order. ``seq_base`` must exceed every sequence
        number of this agent's earlier incarnations (peers drop a seen (sender, seq) as a
        duplicate): e.g. the restart's clock in nanoseconds. Whether this agent itself was
        declared lost is the caller's to check first: then it must not resume.
        """
        if self._begun:
            raise ChaskiError(f"agent {self.agent}: resume needs a fresh dispatcher, not one that has started")
        if seq_base <= 0:
            raise ChaskiError(f"agent {self.agent}: resume needs a sequence base > 0, got {seq_base}")
        self._begun = True
        steps = self._recovered_steps(history, through)
        if steps is None:
            return self._finish(Output(), now)
        self._resolved_through = through
        for when, batch in steps:
            t = self.table  # re-rooting may move it between steps; names and ranks stay
            if isinstance(batch, LossClaim):
                self._apply_loss(batch, Output())
                continue
            events = [t.index[m.event] for m in batch]
            performers = [t.rank[m.agent] for m in batch]
            mask = self.batch_mask(events, performers, when)
            if not mask.any():
                self._fail(f"the recovered history cannot be applied at {when:.3f} ({', '.join(m.event for m in batch)})")
                return self._finish(Output(), now)
            self.stats.executions_from_peers += len(events)
            self._execute(events, performers, when, mask, Output())
        self.ready |= self.executed
        self.seq = seq_base
        for peer in self.table.agents:
            self.last_heard[peer] = now
        self.log.append(f"{now:.3f} resumed from the recovered history (through {through:.3f})")
        for msg in recent:
            if isinstance(msg, (Claim, LossClaim)) and msg.time <= through + TIME_EPS:
                continue  # settled already: its outcome is in the history
            self._take(msg, now)
        return self.tick(now)

    def on_message(self, msg: object, now: float) -> Output:
        """Take a peer's message; foreign, malformed and duplicate ones are counted and dropped."""
        out = Output()
        if not self._take(msg, now):
            return self._finish(out, now)
        return self.tick(now, out)

    def on_robot_done(self, activity: str, now: float) -> Output:
        """My robot finished the work of ``activity``: its end may now be claimed."""
        out = Output()
        t = self.table
        i = t.act_index.get(activity)
        if i is None or self.running != i:
            self.log.append(f"{now:.3f} robot reported {activity!r}, which it is not running; ignored")
            return self.tick(now, out)
        x = int(t.end_ev[i])
        if not self.ready[x]:
            self.ready[x] = True
            out.messages.append(Ready(self.agent, t.plan_hash, t.events[x], now))
        return self.tick(now, out)

    def tick(self, now: float, out: Output | None = None) -> Output:
        """Resolve due claims, watch peers and deadlines, and claim what this agent should do next."""
        out = out or Output()
        if self.failure is not None or self.done:
            return self._finish(out, now)
        # a call that resolves claims has enough to do: it leaves the move onto the live
        # candidates to the next one that does not (or to the last one)
        self._maybe_reroot(defer=any(p[0][0] <= now + TIME_EPS for p in self.pending))
        self._resolve(now, out)
        if self.failure is None and not self.done:
            self._watch_peers(now, out)
            self._kill_overdue(now)
            if self.failure is None:
                self._decide(now, out)
        if self.finished:
            self._maybe_reroot()
        return self._finish(out, now)

    def _finish(self, out: Output, now: float) -> Output:
        if self.failure is not None or self.done:
            out.wake_at = None
            return out
        times = [p[0][0] for p in self.pending]
        times.append(self.next_heartbeat)
        times += [
            self.last_heard.get(p, now) + self.loss_timeout + TIME_EPS
            for p in self.table.agents
            if p != self.agent and p not in self.lost and p not in self.loss_claimed
        ]
        times += [] if out.wake_at is None else [out.wake_at]
        deadline = self._next_deadline()
        if deadline is not None:
            times.append(deadline + 2 * TIME_EPS)
        future = [x for x in times if x > now]
        out.wake_at = min(future) if future else None
        return out
