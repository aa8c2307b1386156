"""A dispatcher that grows its table: drawn candidates topped up after the executions, in step with the team.

A plan with millions of components dispatches on a few hundred drawn ones (``chaski_core.sample``);
that is sound and free of dead ends, but each execution prunes the drawn set, and the schedules
only dropped components allow are refused. ``GrowingDispatcher`` wins them back: at a *growth
point* it draws ``Growth.extra`` more components that agree with the history
(``sample.agreeing_components``, no enumeration) and takes, for each event not executed, a
component that lets it happen at its exact earliest time and one at its latest
where the kept and the drawn do not reach it (``sample.window_witnesses``; ``Growth.witnesses``),
so that the grown table offers every event its exact window as of the growth point; it builds a successor dispatcher on the drawn
components still agreeing plus the new ones, brings it to the history (``ClaimRules.replay``) and
hands over to it at the *switch*, ``Growth.lead`` seconds later.

Every agent must grow alike, or they would resolve the same claims on different tables. So
everything is a function of the common history: a growth point is the first execution instant
at or after the last switch (its history: every execution and loss claim up to it), the draw's
seed comes from that history, the successor's candidates are the pool's (the components of the
table the last switch built, the same at every agent) that agree with it, plus the new draws;
and the switch is at one plan time, so the claims for times up to it are resolved on the old
table and the later ones on the new, at every agent. Between the growth point and the switch
the successor is built (``build``: the draw, its table, the replay over the history up to the
growth point) and kept up with the old dispatcher (``_sync``: what executed since, the promises
as commanded, its D-aware bounds). That work is handed out as jobs (``build_job``) that read
nothing the calls change, their inputs taken when handed out, so a driver runs them where they
do not hold up a call: the simulation between calls, the ROS node on a thread beside its
executor; the switch's first call waits for a job still out and does what is left. The switch itself is
a few calls, each bounded as any call is: the old dispatcher's calls at the switch's time, to
the end of their work; the hand-over; then the successor's first call. What comes meanwhile
waits for the successor, as inputs wait behind a dispatcher's work (``slices``).

The hand-over (``_enter``) keeps what the team relies on. The successor holds what was
executed since the growth point, takes over the claims in flight and what peers said
(``ClaimRules``' state) and the promises to running robots as commanded (``RobotPromises.carry``:
a candidate of the old table keeps a promise iff it was a witness there; a new one iff a
promise made now could have been that window). Since its candidates hold the old table's live
ones with the same networks, every old witness is one in the successor: the grant rule's
invariant (some witness after every grant) carries over, and a claim the old table would grant,
the new one grants too. The switch is checked: if an old live candidate or witness is not one in
the successor, it is abandoned, at every agent alike, and the team goes on on the old table.
"""

from __future__ import annotations

import copy
import math
import threading
import time as _wall
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..baseline import ComponentSTN, ComponentSTNSet
from ..errors import ChaskiError
from ..plan import Plan
from ..protocol import Execution, LossClaim
from ..sample import agreeing_components, window_witnesses
from ..stn import distance_matrix
from .common import TIME_EPS, BoolArray, FloatArray, IntArray, Output
from .dispatcher import Dispatcher
from .table import CandidateTable

__all__ = ["Growth", "GrowthStats", "GrowingDispatcher", "component_key"]

#: the claims part's state a successor takes over from the dispatcher it follows (``_enter``)
_CLAIM_STATE = (
    "ready",
    "waited",
    "lost",
    "pending",
    "seen",
    "last_heard",
    "loss_claimed",
    "declared_lost",
    "lost_by",
    "seq",
    "epoch_repeat",
    "my_claims",
    "next_heartbeat",
    "_resolved_through",
)

Key = tuple[tuple[str, ...], tuple[tuple[str, tuple[str, ...]], ...]]


@dataclass(frozen=True)
class Growth:
    """How a ``GrowingDispatcher`` grows: ``extra`` components drawn at each growth point, the
    switch ``lead`` seconds after it, and the draws' ``seed`` (every agent must use the same);
    with ``witnesses``, also a witness of each pending event's exact earliest and latest time
    that the kept and the drawn components do not reach (``sample.window_witnesses``), so that
    the grown table offers every event its exact window as of the growth point (off by default:
    on the shipped plans the draws reach them already, and the searches that prove it cost up to
    a second a build, README)."""

    extra: int = 50
    lead: float = 0.5
    seed: int = 0
    witnesses: bool = False

    def __post_init__(self) -> None:
        if self.extra < 1 or not self.lead > 0 or not math.isfinite(self.lead):
            raise ChaskiError(f"growth needs extra >= 1 and a finite lead > 0, got {self.extra} and {self.lead}")


@dataclass
class GrowthStats:
    """What growing did: switches made, growth points with nothing new to draw, switches
    abandoned (an old witness not one in the successor), switches whose first call had to build
    or wait for a job still out (and the wall seconds it waited), jobs that failed (their growth
    point's successor then built by the switch's first call), components added, the plan times
    of the switches, and the wall seconds of each build."""

    switches: int = 0
    nothing_new: int = 0
    abandoned: int = 0
    late_builds: int = 0
    late_wait_seconds: float = 0.0
    failed_jobs: int = 0
    added: int = 0
    switch_times: list[float] = field(default_factory=list)
    build_seconds: list[float] = field(default_factory=list)


def component_key(activities: Sequence[str], agents: Mapping[str, str], orders: Mapping[str, Sequence[str]]) -> Key:
    """A component's identity: who does each activity, and each agent's sequence."""
    return tuple(agents[a] for a in activities), tuple(sorted((g, tuple(s)) for g, s in orders.items() if s))


def _keys_of(table: CandidateTable) -> list[Key]:
    """The identity of each of ``table``'s candidates, in column order."""
    return [component_key(table.activities, table.assignments[int(a)], table.orders[k]) for k, a in enumerate(table.cand_assign)]


def _apsps(plan: Plan, comps: Sequence[ComponentSTN]) -> FloatArray:
    """[component, event, event]: each component's all-pairs shortest paths, from its network."""
    n = len(plan.events)
    if not comps:
        return np.zeros((0, n, n))
    d = np.stack([distance_matrix(n, c.network) for c in comps])
    for k in range(n):
        np.minimum(d, d[:, :, k : k + 1] + d[:, k : k + 1, :], out=d)
    return d


def _pinned(plan: Plan, apsp: FloatArray, history: Mapping[str, tuple[float, str]]) -> FloatArray:
    """``apsp`` (stacked) with the times of ``history`` pinned after the epoch's."""
    ep = plan.index[plan.epoch]
    t0 = history[plan.epoch][0] if plan.epoch in history else 0.0
    d = apsp.copy()
    for e, (when, _) in history.items():
        x = plan.index[e]
        if x == ep:
            continue
        for u, v, w in ((ep, x, when - t0), (x, ep, t0 - when)):
            np.minimum(d, d[:, :, u : u + 1] + w + d[:, v : v + 1, :], out=d)
    return d


def _agreeing(
    plan: Plan, apsp: FloatArray, comps: Sequence[ComponentSTN], history: Mapping[str, tuple[float, str]]
) -> tuple[BoolArray, FloatArray]:
    """Which components agree with ``history`` (its performers, and its times pinned in the
    network), and the pinned networks of those that do."""
    owned = [(act, who) for e, (_, who) in history.items() if (act := plan.owner[e]) is not None]
    ok = np.array([all(c.agents[act] == who for act, who in owned) for c in comps], dtype=bool)
    n = len(plan.events)
    if not ok.any():
        return ok, np.zeros((0, n, n))
    d = _pinned(plan, apsp[ok], history)
    good = (np.diagonal(d, axis1=1, axis2=2) >= -TIME_EPS).all(axis=1)
    ok[np.flatnonzero(ok)] = good
    return ok, d[good]


def _offered(plan: Plan, pinned: FloatArray, history: Mapping[str, tuple[float, str]]) -> dict[str, tuple[float, float]]:
    """Per event not in ``history``: the earliest and latest time some of the ``pinned`` networks give it."""
    if not len(pinned):
        return {}
    ep = plan.index[plan.epoch]
    t0 = history[plan.epoch][0] if plan.epoch in history else 0.0
    lo, hi = t0 - pinned[:, :, ep].max(axis=0), t0 + pinned[:, ep, :].max(axis=0)
    return {e: (float(lo[x]), float(hi[x])) for x, e in enumerate(plan.events) if e not in history}


@dataclass
class _Pool:
    """The components a successor may keep: those of the table the last switch built (the same at
    every agent), with their identities and shortest paths."""

    comps: tuple[ComponentSTN, ...]
    keys: list[Key]
    apsp: FloatArray


@dataclass
class _Due:
    """A growth point and its switch: the history up to the point, and the successor once built."""

    point: float
    switch: float
    history: dict[str, tuple[float, str]]
    messages: list[Execution | LossClaim]
    built: bool = False
    successor: Dispatcher | None = None
    pool: _Pool | None = None
    added: int = 0  # components drawn anew into the successor's table
    synced: tuple[Any, ...] | None = None  # what of the old dispatcher's history the successor holds (``_sync``)
    error: str | None = None  # a job that raised (the switch's first call builds the successor again)
    failed: bool = False  # a job for this growth point failed: no more jobs, the switch builds it


#: what ``_sync`` applies to a successor, taken from the old dispatcher when the job is handed out:
#: its mark, the history messages and their last time, the promises as commanded, the old columns
_SyncInputs = tuple[tuple[Any, ...], list[Execution | LossClaim], float, list[tuple[Any, ...]], BoolArray]


def _history_messages(d: Dispatcher, through: float) -> list[Execution | LossClaim]:
    """What ``d`` executed and the loss claims that stood, for times up to ``through``, as messages."""
    t = d.state.table
    out: list[Execution | LossClaim] = []
    for x in np.flatnonzero(d.state.executed).tolist():
        when = float(d.state.time[x])
        if when <= through + TIME_EPS:
            who = t.agents[int(d.state.by[x])]
            out.append(Execution(who, t.plan_hash, t.events[x], when, who))
    for lost, (when, rank) in d.claims.lost_by.items():
        if when <= through + TIME_EPS:
            out.append(LossClaim(t.agents[rank], t.plan_hash, 0, when, lost))
    return out


def _mark(d: Dispatcher) -> tuple[Any, ...]:
    """What a successor must follow of ``d``: how much it executed, the losses, the promises."""
    return int(d.state.executed.sum()), len(d.claims.lost_by), tuple(sorted(d.promises.finish.items()))


class GrowingDispatcher:
    """A ``Dispatcher`` on drawn components that tops its table up after executions (``Growth``).

    The same calls as a ``Dispatcher`` (``start``, ``on_message``, ``on_robot_done``, ``tick``,
    ``robot_goal``; what it holds is read through, ``history()``, ``failure``, ...), on the one it
    runs now (``current``). ``wants_build`` says there is work to do beside the calls (a successor
    to build, or to bring to the history since): ``build_job`` hands it out as a job that may run
    on another thread while calls go on (one job out at a time), ``build`` runs it here and now;
    what is left of it at the switch, the switch's first call does (waiting for a job still out).
    ``shared`` (optional, one dict for all agents of a process) lets them share the successor's
    table, which is immutable, rather than each build its own.
    """

    def __init__(
        self,
        comps: ComponentSTNSet,
        agent: str,
        growth: Growth,
        table: CandidateTable | None = None,
        shared: dict[Any, Any] | None = None,
        **config: Any,
    ) -> None:
        self.plan = comps.plan
        self.growth = growth
        self.config = config
        self.table = table if table is not None else CandidateTable.from_components(comps)
        if len(comps.components) != self.table.K:
            raise ChaskiError(f"the table has {self.table.K} candidates, the components {len(comps.components)}")
        self.current = Dispatcher(self.table, agent, **config)
        self.pool: _Pool | None = None  # the first growth point builds it: most runs never need it
        self._comps = comps.components
        self.shared = shared
        self.due: _Due | None = None
        self._after = -math.inf  # growth points are instants at or after this (the last switch)
        self.growth_stats = GrowthStats()
        self._entering: _Due | None = None
        self._phase: str | None = None  # the switch under way: "old" (its calls at the switch), "enter"
        self._inbox: list[tuple[str, Any]] = []  # inputs that came while a switch was under way
        self._cols: tuple[CandidateTable, CandidateTable, IntArray, BoolArray] | None = None
        self._job: threading.Event | None = None  # the job handed out, set once it has run

    def __getattr__(self, name: str) -> Any:
        # what the dispatcher running now holds (``history()``, ``failure``, ``stats``, ...)
        return getattr(self.__dict__["current"], name)

    # -- the calls --------------------------------------------------------------------------

    def prepare(self) -> None:
        self.current.prepare()

    def resume(self, *args: Any, **kwargs: Any) -> Output:
        raise ChaskiError(
            f"agent {self.current.config.agent}: a growing dispatcher does not resume (which table the team is on"
            " is not in the recovered history); restart on the drawn candidates without growth"
        )

    def start(self, now: float) -> Output:
        return self._after_call(self.current.start(now), now)

    def on_message(self, msg: object, now: float) -> Output:
        return self._call(now, ("message", msg))

    def on_robot_done(self, activity: str, now: float) -> Output:
        return self._call(now, ("robot done", (activity, now)))

    def tick(self, now: float, out: Output | None = None) -> Output:
        got = self._call(now, None)
        return got if out is None else self._merge(out, got)

    def _call(self, now: float, given: tuple[str, Any] | None) -> Output:
        """A call: a step of the switch while one is under way (an input that comes meanwhile waits
        for the successor), else the current dispatcher's call, with the inputs that waited first."""
        out, switching = self._switch_steps(now)
        if switching:
            if given is not None:
                self._inbox.append(given)
            out.wake_at = now  # the rest of the switch, each step a call of its own: at once
            return out
        d = self.current
        if self._inbox:  # taken as the dispatcher takes inputs that waited behind its work
            d.slices.inbox.extend(self._inbox)
            self._inbox.clear()
            if given is not None:
                d.slices.inbox.append(given)
            got = d.tick(now)
        elif given is None:
            got = d.tick(now)
        elif given[0] == "message":
            got = d.on_message(given[1], now)
        else:
            got = d.on_robot_done(given[1][0], now)
        return self._after_call(self._merge(out, got), now)

    @property
    def wants_build(self) -> bool:
        """A successor is due and not built, or built and behind the history (``_sync``), no job is
        out, and no switch is under way (its steps bring the successor up themselves)."""
        due = self.due
        if due is None or due.failed or self.current.finished or self._phase is not None:
            return False
        if self._job is not None and not self._job.is_set():
            return False
        if not due.built:
            return True
        return due.successor is not None and due.synced != _mark(self.current)

    # -- growing ----------------------------------------------------------------------------

    @staticmethod
    def _merge(out: Output, more: Output) -> Output:
        out.messages += more.messages
        out.commands += more.commands
        out.wake_at = more.wake_at
        return out

    def _after_call(self, out: Output, now: float) -> Output:
        """A growth point found, if the history has reached one; the switch's time as a wake-up."""
        d = self.current
        # an instant is taken once resolved at its end: no work left, no claim for it pending
        settled = not d.slices.busy and not any(p[0][0] <= now + TIME_EPS for p in d.claims.pending)
        if self.due is None and not d.finished and settled:
            times = d.state.time[d.state.executed]
            later = times[(times >= self._after - TIME_EPS) & (times <= now + TIME_EPS)]
            if later.size:
                point = float(later.min())
                msgs = _history_messages(d, point)
                hist = {m.event: (m.time, m.agent) for m in msgs if isinstance(m, Execution)}
                self.due = _Due(point, point + self.growth.lead, hist, msgs)
        if self.due is not None and not d.finished and self.due.switch > now:
            out.wake_at = self.due.switch if out.wake_at is None else min(out.wake_at, self.due.switch)
        return out

    def _pool(self) -> _Pool:
        if self.pool is None:
            keys = [component_key(self.table.activities, c.agents, c.orders) for c in self._comps]
            self.pool = _Pool(self._comps, keys, _apsps(self.plan, self._comps))
        return self.pool

    def _grown(self, due: _Due) -> tuple[CandidateTable, _Pool] | None:
        """The successor's table and pool: the pool's components that agree with the growth point's
        history, then those drawn anew that are not among them (None: nothing new)."""
        pool = self._pool()
        agree, pinned = _agreeing(self.plan, pool.apsp, pool.comps, due.history)
        kept = np.flatnonzero(agree).tolist()
        seed = self.growth.seed + 7919 * len(due.history) + round(due.point * 1000)
        have = {pool.keys[k] for k in kept}
        new: list[ComponentSTN] = []

        def take(found: Sequence[ComponentSTN]) -> None:
            for c in found:
                key = component_key(self.table.activities, c.agents, c.orders)
                if key not in have:
                    have.add(key)
                    new.append(c)

        take(agreeing_components(self.plan, due.history, self.growth.extra, seed).components)
        new_apsp = _apsps(self.plan, new)
        if self.growth.witnesses:
            # only the bounds the kept and the drawn do not reach yet: the searches start from theirs
            known = _offered(self.plan, np.concatenate([pinned, _pinned(self.plan, new_apsp, due.history)]), due.history)
            drawn = len(new)
            take(window_witnesses(self.plan, due.history, known).components)
            new_apsp = np.concatenate([new_apsp, _apsps(self.plan, new[drawn:])])
        if not new:
            return None
        comps = (*(pool.comps[k] for k in kept), *new)
        keys = [pool.keys[k] for k in kept] + [component_key(self.table.activities, c.agents, c.orders) for c in new]
        grown = _Pool(comps, keys, np.concatenate([pool.apsp[kept], new_apsp]))
        return CandidateTable.from_components(ComponentSTNSet(self.plan, comps, 0.0)), grown

    def build(self) -> None:
        """Run the work beside the calls here and now (``build_job``), if there is any."""
        job = self.build_job()
        if job is not None:
            job()
            self._reap()

    def build_job(self) -> Callable[[], None] | None:
        """The work beside the calls, as a job: build the successor due (the draw, its table, shared
        where the agents share one, and the replay up to the growth point), or bring the one built
        to the history since (``_sync``), its inputs taken now. A job touches the growth point's
        successor and pool alone, never the dispatcher the calls run, so a driver may run it on a
        thread of its own; until it has run no other is handed out, and the switch waits for it.
        A job that raises is counted (``GrowthStats.failed_jobs``) and its successor dropped; the
        switch's first call builds it again in place, so that every agent switches alike whatever
        failed at one of them, and raises ``ChaskiError`` if that fails too."""
        self._reap()
        if not self.wants_build:
            return None
        due = self.due
        assert due is not None
        work: Callable[[], None]
        if due.built:
            inputs = self._sync_inputs(due, settled_only=True)
            if inputs is None:
                return None
            work = lambda: self._apply_sync(due, inputs)  # noqa: E731
        else:
            work = lambda: self._build_successor(due)  # noqa: E731
        done = self._job = threading.Event()

        def job() -> None:
            try:
                work()
            except Exception as exc:  # a job on a thread must not die silently: the switch is told
                due.error = f"{type(exc).__name__}: {exc}"
            finally:
                done.set()

        return job

    def _reap(self) -> None:
        """Take back the job handed out once it has run (its failure counted and logged)."""
        if self._job is None or not self._job.is_set():
            return
        self._job = None
        due = self.due
        if due is not None and due.error is not None:
            self.growth_stats.failed_jobs += 1
            self.current.state.log.append(
                f"growth at {due.point:.3f}: the successor's job failed ({due.error}); the switch builds it again"
            )
            # what the job left may be half done: the switch's first call starts again from scratch
            due.error, due.failed = None, True
            due.built, due.successor, due.pool, due.synced, due.added = False, None, None, None, 0

    def _build_successor(self, due: _Due) -> None:
        t0 = _wall.perf_counter()
        losses = tuple(sorted((m.lost, m.time) for m in due.messages if isinstance(m, LossClaim)))
        key = (due.point, tuple(sorted(due.history.items())), losses)
        if self.shared is not None and key in self.shared:
            grown = self.shared[key]
        else:
            grown = self._grown(due)
            if self.shared is not None:
                self.shared[key] = grown
        if grown is not None:
            succ = Dispatcher(grown[0], self.current.config.agent, **self.config)
            if succ.claims.replay(due.messages, due.point):
                due.successor, due.pool = succ, grown[1]
                before = set(self._pool().keys)
                due.added = sum(1 for k in grown[1].keys if k not in before)
        due.built = True  # last: whoever sees it built sees the successor whole
        self.growth_stats.build_seconds.append(_wall.perf_counter() - t0)

    def _switch_steps(self, now: float) -> tuple[Output, bool]:
        """The switch, a step per call: the old dispatcher's calls at the switch's time, to the end of
        their work (the claims for times up to it are the old table's, at every agent), then the
        hand-over (``_enter``); the successor's first call is the next one. True while it is under
        way (the caller calls again at once)."""
        out = Output()
        due = self.due
        if due is None or now < due.switch - TIME_EPS or self.current.finished:
            return out, False
        old = self.current
        late = False
        if self._job is not None and not self._job.is_set():
            # every agent switches alike: the switch cannot go without the job, nor beside it (both
            # would bring the successor up)
            late = self._phase is None
            t0 = _wall.perf_counter()
            self._job.wait()
            self.growth_stats.late_wait_seconds += _wall.perf_counter() - t0
        self._reap()
        if self._phase is None:
            if not due.built:
                late = True
                try:
                    self._build_successor(due)
                except Exception as exc:
                    raise ChaskiError(
                        f"agent {old.config.agent}: the grown table due at {due.switch:.3f} (growth point {due.point:.3f})"
                        f" could not be built: {type(exc).__name__}: {exc}"
                    ) from exc
            self.growth_stats.late_builds += late
            if due.successor is None or due.pool is None:
                self.growth_stats.nothing_new += 1
                self._done_with(due)
                return out, False
            self._phase = "old"
        if self._phase == "old":
            got = old.tick(due.switch)
            self._merge(out, got)
            if got.wake_at is not None and got.wake_at <= due.switch and not old.finished:
                return out, True  # the old one's work at the switch goes on in the next call
            if old.finished:
                self._done_with(due)
                return out, False
            self._phase = "enter"
            return out, True
        assert due.successor is not None and due.pool is not None
        self._entering = due
        if self._enter(due.successor, old, due.point, due.switch):
            self.current = due.successor
            self.pool = due.pool
            self.table = due.successor.state.table
            self.growth_stats.switches += 1
            self.growth_stats.switch_times.append(due.switch)
            self.growth_stats.added += due.added
        else:
            self.growth_stats.abandoned += 1
        self._done_with(due)
        return out, True

    def _done_with(self, due: _Due) -> None:
        self.due = self._entering = self._phase = None
        self._after = due.switch

    def _columns(self, succ: Dispatcher, old: Dispatcher) -> tuple[IntArray, BoolArray]:
        """Per column of ``old``'s table, its column in ``succ``'s (-1: none); and which of
        ``succ``'s columns were ``old``'s (cached per pair of tables)."""
        t, ot = succ.state.table, old.state.table
        if self._cols is None or self._cols[0] is not t or self._cols[1] is not ot:
            col = {k: i for i, k in enumerate(_keys_of(t))}
            old_cols = np.array([col.get(k, -1) for k in _keys_of(ot)], dtype=np.int64)
            known = np.zeros(t.K, dtype=bool)
            known[old_cols[old_cols >= 0]] = True
            self._cols = (t, ot, old_cols, known)
        return self._cols[2], self._cols[3]

    def _mapped(self, succ: Dispatcher, old: Dispatcher, mask: BoolArray) -> BoolArray:
        """``mask``, over ``old``'s columns, as the same candidates among ``succ``'s."""
        old_cols, _ = self._columns(succ, old)
        out = np.zeros(succ.state.table.K, dtype=bool)
        out[old_cols[mask & (old_cols >= 0)]] = True
        return out

    def _sync(self, due: _Due) -> bool:
        """Bring the successor to what the old dispatcher has executed and promised so far: the
        executions since (``ClaimRules.replay``), the promises as commanded (``RobotPromises.carry``,
        at the switch's time) and its D-aware bounds, so that the switch has little left to do.
        False where the old history cannot be applied."""
        inputs = self._sync_inputs(due)
        if inputs is not None:
            self._apply_sync(due, inputs)
        return due.successor is not None

    def _sync_inputs(self, due: _Due, settled_only: bool = False) -> _SyncInputs | None:
        """What ``_apply_sync`` needs of the old dispatcher, read now (None: the successor holds it,
        or, with ``settled_only``, the old one's last instant is not resolved yet: a successor is
        brought up by whole instants, so what it holds does not depend on when its jobs ran)."""
        old, succ = self.current, due.successor
        if succ is None:
            return None
        op = old.promises
        mark = _mark(old)
        if due.synced == mark:
            return None
        # through the last execution or loss claim: a loss after every execution is history too
        times = [*old.state.time[old.state.executed].tolist(), *(when for when, _ in old.claims.lost_by.values())]
        last = float(max(times, default=0.0))
        if settled_only and (old.slices.busy or any(p[0][0] <= last + TIME_EPS for p in old.claims.pending)):
            return None
        _, known = self._columns(succ, old)
        order = sorted(op.finish, key=lambda j: (float(old.state.time[int(old.state.table.start_ev[j])]), j))
        promises = [(j, *op.finish[j], self._mapped(succ, old, op._pdist[j].keep)) for j in order]
        return mark, _history_messages(old, last), last, promises, known.copy()

    @staticmethod
    def _apply_sync(due: _Due, inputs: _SyncInputs) -> None:
        """Apply ``inputs`` to the successor alone; where the history cannot be applied, no switch."""
        mark, messages, last, promises, known = inputs
        succ = due.successor
        assert succ is not None
        if not succ.claims.replay(messages, last):
            due.successor = None
            return
        succ.promises.carry(promises, known, due.switch)
        succ.windows.d_bounds()  # brought up to date now, not by the first call after the switch
        due.synced = mark

    def _enter(self, succ: Dispatcher, old: Dispatcher, point: float, switch: float) -> bool:
        """Bring ``succ`` from where ``_sync`` left it to ``old``'s state at the switch; False (and
        ``old`` goes on) where an old live candidate or witness is not one in ``succ``."""
        due = self._entering
        assert due is not None and due.successor is succ
        if not self._sync(due):
            return False
        same = np.array_equal(succ.state.executed, old.state.executed) and np.array_equal(succ.state.by, old.state.by)
        if not same or not np.allclose(
            succ.state.time[old.state.executed], old.state.time[old.state.executed], rtol=0, atol=TIME_EPS
        ):
            return False  # not the same history: nothing the team relies on may be lost
        succ.state._kill_overdue(switch)
        if succ.state.failure is not None:
            return False
        old_cols, _ = self._columns(succ, old)
        t = succ.state.table
        if (old.state.alive & (old_cols < 0)).any():
            return False  # an old live candidate is not in the successor's table
        if (self._mapped(succ, old, old.state.alive) & ~succ.state.alive).any():
            return False  # an old live candidate the successor dropped
        if (self._mapped(succ, old, old.promises._witnesses()) & ~succ.promises._witnesses()).any():
            return False  # an old witness that is not one in the successor
        for name in _CLAIM_STATE:
            setattr(succ.claims, name, copy.copy(getattr(old.claims, name)))
        succ.promises.running = old.promises.running
        succ.state.stats = old.state.stats
        succ.state.log = old.state.log
        succ.state.log.append(
            f"{switch:.3f} grew to {t.K} candidates ({int(succ.state.alive.sum())} alive) from {int(old.state.alive.sum())}"
            f" (history up to {point:.3f})"
        )
        succ._begun = succ._prepared = True
        return True
