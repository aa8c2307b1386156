"""The Dispatcher: FAST-MAP-DISPATCH for one agent, composing the parts of the rooms below.

A pure state machine: ``start``, ``on_message``, ``on_robot_done`` and ``tick`` take the time and
return an ``Output`` (messages, robot commands, the next wake-up); it never reads a clock. Each
tick resolves the claims due, watches peers and deadlines, and decides what to claim next; that
work runs as steps (``_tick_steps``), a bounded slice of them per call (``slices``), and an input
that comes while some are left waits behind them. It
builds one ``DispatchConfig`` and the parts, each over those it reads (the execution state; the
D-aware windows; the promises; the claims; the choice), and owns only whether it has begun; the
names the single class of old had stay readable here (``d.table``, ``d.history()``, ...).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Generic, TypeVar, overload

from ..errors import ChaskiError
from ..protocol import Claim, Execution, LossClaim, StartActivity
from .claims import ClaimRules
from .common import TIME_EPS, DispatchConfig, Output, Policy, keep_most_candidates
from .policy import ClaimChoice
from .promises import RobotPromises
from .settle import SettleWindows, all_doomed
from .slices import Slices, Steps
from .state import ExecutionState
from .table import CandidateTable

T = TypeVar("T")

__all__ = ["Dispatcher", "at_once"]


class _Of(Generic[T]):
    """A read-only name of the Dispatcher for what one of its parts holds (``d.table`` is
    ``d.state.table``, ``d.window`` is ``d.state.window``): the face of the one class it was, kept."""

    def __init__(self, get: Callable[[Dispatcher], T]) -> None:
        self.get = get

    @overload
    def __get__(self, obj: None, owner: type[Dispatcher]) -> _Of[T]: ...
    @overload
    def __get__(self, obj: Dispatcher, owner: type[Dispatcher]) -> T: ...
    def __get__(self, obj: Dispatcher | None, owner: type[Dispatcher]) -> _Of[T] | T:
        return self if obj is None else self.get(obj)

    def __set__(self, obj: Dispatcher, value: T) -> None:
        raise AttributeError("read-only: set it on the part that owns it")


class Dispatcher:
    """FAST-MAP-DISPATCH for one agent. Call ``start``, then ``on_message``, ``on_robot_done`` and
    ``tick`` with the current time; act on the returned messages and commands; call ``tick``
    again no later than ``wake_at`` (at once where it is the call's own time: a call does a
    bounded slice of its work, ``slices``, and the next goes on with it).

    It composes the parts, each over the ones it reads: ``state`` (``ExecutionState``), ``windows``
    (``SettleWindows``), ``promises`` (``RobotPromises``), ``claims`` (``ClaimRules``) and ``choice``
    (``ClaimChoice``), all reading one ``config``; what they hold is also readable here by name.
    """

    config: DispatchConfig
    state: ExecutionState
    windows: SettleWindows
    promises: RobotPromises
    claims: ClaimRules
    choice: ClaimChoice

    # the execution state
    table = _Of(lambda d: d.state.table)
    alive = _Of(lambda d: d.state.alive)
    executed = _Of(lambda d: d.state.executed)
    failure = _Of(lambda d: d.state.failure)
    log = _Of(lambda d: d.state.log)
    stats = _Of(lambda d: d.state.stats)
    done = _Of(lambda d: d.state.done)
    finished = _Of(lambda d: d.state.finished)
    history = _Of(lambda d: d.state.history)
    window = _Of(lambda d: d.state.window)
    group_window = _Of(lambda d: d.state.group_window)
    enabled = _Of(lambda d: d.state.enabled)
    enabled_windows = _Of(lambda d: d.state.enabled_windows)
    performer_ok = _Of(lambda d: d.state.performer_ok)
    frontier = _Of(lambda d: d.state.frontier)
    batch_mask = _Of(lambda d: d.state.batch_mask)
    # the D-aware windows, the promises, the claims, the choice
    d_bounds = _Of(lambda d: d.windows.d_bounds)
    running = _Of(lambda d: d.promises.running)
    grantable = _Of(lambda d: d.promises.grantable)
    ready = _Of(lambda d: d.claims.ready)
    lost = _Of(lambda d: d.claims.lost)
    declared_lost = _Of(lambda d: d.claims.declared_lost)
    pending = _Of(lambda d: d.claims.pending)
    seq = _Of(lambda d: d.claims.seq)
    last_heard = _Of(lambda d: d.claims.last_heard)
    my_claims = _Of(lambda d: d.claims.my_claims)
    options = _Of(lambda d: d.choice.options)
    groups_of = _Of(lambda d: d.choice.groups_of)
    # the configuration
    agent = _Of(lambda d: d.config.agent)
    settle = _Of(lambda d: d.config.settle)
    heartbeat = _Of(lambda d: d.config.heartbeat)
    loss_timeout = _Of(lambda d: d.config.loss_timeout)
    policy = _Of(lambda d: d.config.policy)
    reroot = _Of(lambda d: d.config.reroot)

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
        self.config = DispatchConfig(agent, settle, heartbeat, loss_timeout, policy, reroot)
        self.state = ExecutionState(table, self.config)
        self.windows = SettleWindows(self.state)
        self.promises = RobotPromises(self.state, self.windows)
        self.claims = ClaimRules(self.state, self.promises)
        self.choice = ClaimChoice(self.state, self.windows, self.promises, self.claims)
        #: the work left of the last call, its output so far and the inputs queued behind it (``slices``)
        self.slices = Slices()
        self._begun = False  # by ``start`` or ``resume``, once
        self._prepared = False  # the work before the epoch (``prepare``), done once

    def prepare(self) -> None:
        """Do the work before the epoch that needs no time: the D-aware bounds right after it (or
        the failure, naming the largest D that works, when every candidate is doomed under D), the
        first promises' distances and the state right after the epoch. ``start`` does it if it has
        not been done; a node calls it while it loads the plan, before its team fixes the epoch, so
        that ``start`` is no longer than a tick."""
        if self._prepared:
            return
        self._prepared = True
        base = self.windows._d_base()  # the D-aware bounds after the epoch: computed before it, not during the run
        if self.state.table.K and all_doomed(base):
            works = self.windows._largest_settle()
            reason = (
                f"no schedule leaves the settle interval D = {self.config.settle:g} s between the claims that depend on"
                " each other: every candidate is doomed before the epoch; "
                + (f"the largest D that works is about {works:.6g} s" if works else "not even the smallest D works")
            )
            self.state.failure = reason
            self.state.log.append(f"FAILED: {reason}")
        else:
            self.promises._prepare_promises()  # the first promises' distances, before the epoch
            self.state._prepare_epoch()  # the bounds and windows right after it
            self.windows._prepare()  # and a copy of the D-aware bounds to work on from there
            self.choice._prepare()  # what the calls before the epoch read: no time needed either

    def start(self, now: float) -> Output:
        """Begin dispatching at ``now`` (before the epoch, by at least the settle interval)."""
        self._begun = True
        for peer in self.state.table.agents:
            self.claims.last_heard.setdefault(peer, now)
        self.prepare()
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
            raise ChaskiError(f"agent {self.config.agent}: resume needs a fresh dispatcher, not one that has started")
        if seq_base <= 0:
            raise ChaskiError(f"agent {self.config.agent}: resume needs a sequence base > 0, got {seq_base}")
        self._begun = True
        if not self.claims.replay(history, through):
            return self._finish(Output(), now)
        self.claims.ready |= self.state.executed
        self.claims.seq = seq_base
        for peer in self.state.table.agents:
            self.claims.last_heard[peer] = now
        self.state.log.append(f"{now:.3f} resumed from the recovered history (through {through:.3f})")
        for msg in recent:
            if isinstance(msg, (Claim, LossClaim)) and msg.time <= through + TIME_EPS:
                continue  # settled already: its outcome is in the history
            self.claims._take(msg, now)
        return self.tick(now)

    def on_message(self, msg: object, now: float) -> Output:
        """Take a peer's message; foreign, malformed and duplicate ones are counted and dropped.
        While work of an earlier call is left (``wake_at`` was that call's time), it waits behind it."""
        if self.slices.busy:
            self.slices.inbox.append(("message", msg))
            return self.tick(now)
        out = Output()
        if not self.claims._take(msg, now):
            return self._finish(out, now)
        return self.tick(now, out)

    def robot_goal(self) -> StartActivity | None:
        """What this agent's robot runs now: its activity, the start's time and the finish window
        promised to it (the last one commanded), as the command that started it; None when idle.

        After ``resume`` it is what a restarted agent re-attaches to: the goal its old
        incarnation sent and the robot still runs (or has just finished).
        """
        act = self.promises.running
        if act is None:
            return None
        t = self.state.table
        start = float(self.state.time[int(t.start_ev[act])])
        lo, hi = self.promises.finish.get(act, (start, start))
        return StartActivity(t.activities[act], start, lo, hi)

    def on_robot_done(self, activity: str, now: float) -> Output:
        """My robot finished the work of ``activity``: its end may now be claimed. While work of an
        earlier call is left, it waits behind it."""
        if self.slices.busy:
            self.slices.inbox.append(("robot done", (activity, now)))  # with when it came
            return self.tick(now)
        out = Output()
        self.claims.robot_done(activity, now, out)
        return self.tick(now, out)

    def tick(self, now: float, out: Output | None = None) -> Output:
        """Resolve due claims, watch peers and deadlines, and claim what this agent should do next.

        A call does a bounded slice of that work (``slices``); where some is left, or inputs wait
        behind it, ``wake_at`` is ``now``: call again at once, and the next call goes on with it.
        """
        out = out or Output()
        sl = self.slices
        # an input that came while work was left takes its turn first, and then its tick
        if sl.work is None and (not sl.inbox or self.claims.take_input(*sl.inbox.popleft(), now, sl.sink)):
            sl.begin(self._tick_steps(now, sl.sink), now)
        sl.run(out, lambda: self.state.work)
        if self.state.finished:
            # nothing is decided after the end: the rest of the work (its last commands) and the
            # inputs queued are taken now, as the long call and the calls after it would have
            sl.run(out, None)
            while sl.inbox:
                self.claims.take_input(*sl.inbox.popleft(), now, sl.sink)
                sl.run(out, None)
        return self._finish(out, now)

    def _tick_steps(self, now: float, out: Output) -> Steps[None]:
        """What ``tick`` does, in steps (``slices``)."""
        if self.state.failure is not None or self.state.done:
            return
        # a call that resolves claims has enough to do: it leaves the move onto the live
        # candidates to the next ones that do not, a slice each (or to the last one)
        yield from self.state._reroot_steps(defer=any(p[0][0] <= now + TIME_EPS for p in self.claims.pending), step=True)
        yield None
        yield from self.claims._resolve_steps(now, out)
        if self.state.failure is None and not self.state.done:
            self.claims._watch_peers(now, out)
            self.state._kill_overdue(now)
            if self.state.failure is None:
                yield None
                yield from self.choice._decide_steps(now, out)
        if self.state.finished:
            self.state._maybe_reroot()

    def _finish(self, out: Output, now: float) -> Output:
        if self.state.failure is not None or self.state.done:
            out.wake_at = None
            return out
        if self.slices.busy or self.slices.late(now):
            out.wake_at = now  # work left, inputs waiting, or a tick due since the work began: again at once
            return out
        times = [p[0][0] for p in self.claims.pending]
        times.append(self.claims.next_heartbeat)
        times += [
            self.claims.last_heard.get(p, now) + self.config.loss_timeout + TIME_EPS
            for p in self.state.table.agents
            if p != self.config.agent and p not in self.claims.lost and p not in self.claims.loss_claimed
        ]
        times += [] if out.wake_at is None else [out.wake_at]
        deadline = self.state._next_deadline()
        if deadline is not None:
            times.append(deadline + 2 * TIME_EPS)
        future = [x for x in times if x > now]
        out.wake_at = min(future) if future else None
        return out


def at_once(d: Dispatcher, out: Output, now: float) -> Output:
    """``out``, a call's output at ``now``, with what the calls that go on with its work at once add
    (``d.tick(now)`` while ``wake_at`` is ``now``, ``slices``): for a driver that lets the work of a
    call run to its end before anything else (the simulation, offline tools, tests). A new Output:
    ``out`` is left as it was."""
    if out.wake_at is None or out.wake_at > now:
        return out
    merged = Output(list(out.messages), list(out.commands), out.wake_at)
    while merged.wake_at is not None and merged.wake_at <= now:
        more = d.tick(now)
        merged.messages += more.messages
        merged.commands += more.commands
        merged.wake_at = more.wake_at
    return merged
