"""In-process multi-agent simulation: one dispatcher per agent on a simulated clock and network.

The network delays every message by ``delay`` plus a uniform jitter and may deliver copies;
each agent's simulated robot finishes a commanded activity inside the bounds it was last
commanded: by default at a seeded uniform time, or, with ``robot_timing``, always at the window's
low end, always at its high end, or at one of its two ends drawn at random (the cases a real
robot pushes hardest). Everything is deterministic given the seed; the robot-end draws of
``"ends"`` come from a stream of their own, so the other modes and the default keep the run's
random stream exactly as it was. ``lose`` silences an
agent (dispatcher and robot) right after it has executed a given event. ``stall`` pauses some
agents for a while, as a machine that stops and goes on does: everything due to them meanwhile
(messages, wake-ups, their robots' reports) reaches them when they go on. An agent the team
declared lost (``Dispatcher.declared_lost``) has left the run, as a silenced one has: the run
completes if the others do, and its history must agree with theirs as far as it goes.
"""

from __future__ import annotations

import heapq
import math
import random
import threading
import time as _wall
from dataclasses import dataclass, field
from typing import Any

from .baseline import ComponentSTNSet
from .dispatch import CandidateTable, Dispatcher, Output, at_once
from .dispatch.grow import GrowingDispatcher, Growth, GrowthStats
from .errors import ChaskiError
from .protocol import EndActivity, FinishWindow, StartActivity
from .trace import Trace

__all__ = ["ROBOT_TIMINGS", "SimConfig", "SimResult", "simulate"]

#: Where a simulated robot finishes inside its commanded window [lo, hi].
ROBOT_TIMINGS = ("uniform", "low", "high", "ends")


@dataclass(frozen=True)
class SimConfig:
    """Knobs of a simulated run (times in seconds)."""

    seed: int = 0
    delay: float = 0.005
    jitter: float = 0.0
    duplicate: float = 0.0
    settle: float | None = None  # default: delay + jitter + 10 ms, so the settle assumption holds
    heartbeat: float = 0.5
    loss_timeout: float = 2.0
    lose: tuple[str, str] | None = None  # (agent, event): silence agent right after that event
    horizon: float | None = None  # stop (and fail) if the run is not over by then
    reroot: float = 0.25  # the dispatchers' ``reroot`` share (0: stay on the full table)
    robot_timing: str = "uniform"  # one of ROBOT_TIMINGS
    stall: tuple[tuple[str, ...], float, float] | None = None  # (agents, from, seconds): they pause
    #: the plan time a dispatcher call that leaves work (``dispatch.slices``) is taken to last: the
    #: next call, which goes on with it, comes that much later, and what arrives meanwhile waits in
    #: its queue (0: at once, before anything else, as the one long call would have)
    call_time: float = 0.0
    #: grow the drawn candidates after executions (``dispatch.grow``; needs the components drawn)
    grow: Growth | None = None
    #: run each agent's growth jobs on a thread of their own while the calls go on, as the ROS node
    #: does (``GrowingDispatcher.build_job``), rather than between calls: the decisions are the same
    grow_threads: bool = False

    def __post_init__(self) -> None:
        if self.robot_timing not in ROBOT_TIMINGS:
            raise ChaskiError(f"robot timing {self.robot_timing!r}: choose one of {', '.join(ROBOT_TIMINGS)}")
        if self.stall is not None and (not self.stall[0] or not self.stall[2] > 0):
            raise ChaskiError(f"stall {self.stall!r}: name some agents and a positive duration")
        if not self.call_time >= 0:
            raise ChaskiError(f"call time {self.call_time!r}: give a duration >= 0")

    @property
    def settle_interval(self) -> float:
        return self.settle if self.settle is not None else self.delay + self.jitter + 0.01


@dataclass
class SimResult:
    """The outcome of a run: the trace, whether it completed, and what each agent saw."""

    completed: bool
    reason: str | None
    trace: Trace
    agents_agree: bool
    histories: dict[str, dict[str, tuple[float, str]]]
    stats: dict[str, dict[str, int]]
    latency: dict[str, float]  # event -> seconds of dispatcher work spent in the call that executed it (max over agents)
    logs: dict[str, list[str]] = field(default_factory=dict)
    timeline: list[tuple[float, str]] = field(default_factory=list)
    sim_end: float = 0.0
    robot_draws: list[tuple[str, str, float, float, float]] = field(default_factory=list)  # (agent, activity, lo, hi, finish)
    growth: dict[str, GrowthStats] = field(default_factory=dict)  # per agent, with ``SimConfig.grow``

    def extras(self) -> dict[str, Any]:
        return {
            "completed": self.completed,
            "reason": self.reason,
            "agents_agree": self.agents_agree,
            "stats": self.stats,
            "dispatch_seconds": self.latency,
        }


def simulate(table: CandidateTable, config: SimConfig, components: ComponentSTNSet | None = None) -> SimResult:
    """Run one dispatcher per agent until every live agent is done or has failed, or the horizon passes.

    With ``config.grow`` each agent runs a ``GrowingDispatcher`` on ``components`` (those ``table``
    was built from): it builds each successor between calls, so the calls' latency is the
    dispatching's alone, and the builds' wall time is in ``SimResult.growth``."""
    rng = random.Random(config.seed)
    ends_rng = random.Random(f"robot-ends-{config.seed}")  # a stream apart: the network draws stay as in "uniform"
    settle = config.settle_interval
    agents = list(table.agents)
    if config.lose and (config.lose[0] not in table.rank or config.lose[1] not in table.index):
        raise ChaskiError(f"--lose {config.lose[0]}@{config.lose[1]}: unknown agent or event")
    if config.stall and any(a not in table.rank for a in config.stall[0]):
        raise ChaskiError(f"stall {config.stall[0]}: unknown agent (the plan's are {', '.join(agents)})")
    stalled, stall_from, stall_to = (
        (set(config.stall[0]), config.stall[1], config.stall[1] + config.stall[2]) if config.stall else (set(), 0.0, 0.0)
    )
    knobs: dict[str, Any] = {
        "settle": settle,
        "heartbeat": config.heartbeat,
        "loss_timeout": config.loss_timeout,
        "reroot": config.reroot,
    }
    disp: dict[str, Any]
    if config.grow is not None:
        if components is None:
            raise ChaskiError("growing the candidates needs the components the table was built from")
        # one successor table for the agents of a process, built once; not with jobs on threads,
        # where the agents' threads would fill its caches at once (each node builds its own)
        shared: dict[Any, Any] | None = None if config.grow_threads else {}
        disp = {a: GrowingDispatcher(components, a, config.grow, table, shared, **knobs) for a in agents}
    else:
        disp = {a: Dispatcher(table, a, **knobs) for a in agents}
    horizon = config.horizon if config.horizon is not None else _default_horizon(table, config)
    queue: list[tuple[float, int, str, str, Any]] = []
    counter = 0
    wakes: dict[str, set[float]] = {a: set() for a in agents}
    robot_token: dict[str, int] = dict.fromkeys(agents, 0)
    robot_job: dict[str, tuple[str, float] | None] = dict.fromkeys(agents, None)
    silenced: set[str] = set()
    latency: dict[str, float] = {}
    timeline: list[tuple[float, str]] = []
    draws: list[tuple[str, str, float, float, float]] = []

    def push(t: float, kind: str, agent: str, payload: Any) -> None:
        nonlocal counter
        counter += 1
        heapq.heappush(queue, (t, counter, kind, agent, payload))

    def robot_at(agent: str, act: str, lo: float, hi: float, now: float) -> None:
        lo = max(lo, now)
        if not math.isfinite(hi) or hi <= lo:
            f = lo
        elif config.robot_timing == "uniform":
            f = rng.uniform(lo, hi)
        elif config.robot_timing == "low":
            f = lo
        elif config.robot_timing == "high":
            f = hi
        else:
            f = hi if ends_rng.random() < 0.5 else lo
        draws.append((agent, act, lo, hi, f))
        robot_token[agent] += 1
        robot_job[agent] = (act, f)
        push(f, "robot", agent, (act, robot_token[agent]))

    def handle(agent: str, out: Output, now: float, spent: float, before: set[str]) -> None:
        if agent in silenced:
            return
        if config.lose and config.lose[0] == agent and config.lose[1] in disp[agent].history():
            # silent from the instant the event executed: nothing this call produced gets out
            silenced.add(agent)
            timeline.append((now, f"{agent:>8} goes silent (--lose)"))
            return
        for msg in out.messages:
            for peer in agents:
                if peer == agent or peer in silenced:
                    continue
                copies = 2 if rng.random() < config.duplicate else 1
                for _ in range(copies):
                    push(now + config.delay + rng.uniform(0, config.jitter), "msg", peer, msg)
        for cmd in out.commands:
            if isinstance(cmd, StartActivity):
                timeline.append(
                    (cmd.time, f"{agent:>8} starts {cmd.activity} (finish in [{cmd.finish_lo:.3f}, {cmd.finish_hi:.3f}])")
                )
                robot_at(agent, cmd.activity, cmd.finish_lo, cmd.finish_hi, now)
            elif isinstance(cmd, FinishWindow):
                job = robot_job[agent]
                if job is not None and job[0] == cmd.activity and not (cmd.lo - 1e-9 <= job[1] <= cmd.hi + 1e-9):
                    robot_at(agent, cmd.activity, cmd.lo, cmd.hi, now)
            elif isinstance(cmd, EndActivity):
                timeline.append((cmd.time, f"{agent:>8} ends   {cmd.activity}"))
                robot_job[agent] = None
        wake = out.wake_at
        if wake is not None and wake <= now:
            wake = now + config.call_time  # work left: the next call goes on with it
        if wake is not None and wake not in wakes[agent]:
            wakes[agent].add(wake)
            push(wake, "tick", agent, None)
        for e in set(disp[agent].history()) - before:
            latency[e] = max(latency.get(e, 0.0), spent)

    def call(agent: str, now: float, fn: Any, *args: Any) -> None:
        if agent in silenced:
            return
        before = set(disp[agent].history())
        t0 = _wall.perf_counter()
        out = fn(*args, now)
        if config.call_time <= 0:
            out = at_once(disp[agent], out, now)  # work left (a call does a slice of it): again at once
        handle(agent, out, now, _wall.perf_counter() - t0, before)
        if config.grow is not None and disp[agent].wants_build:
            if not config.grow_threads:
                disp[agent].build()  # between calls: the calls' latency is the dispatching's alone
            elif (job := disp[agent].build_job()) is not None:
                jobs.append(threading.Thread(target=job, name=f"grow-{agent}", daemon=True))
                jobs[-1].start()

    jobs: list[threading.Thread] = []
    start = -(settle + 0.01)
    for a in agents:
        call(a, start, disp[a].start)
    steps = 0
    now = start
    while queue:
        live = [a for a in agents if a not in silenced]
        if all(disp[a].finished for a in live):
            break
        now, _, kind, agent, payload = heapq.heappop(queue)
        if now > horizon:
            break
        steps += 1
        if steps > 2_000_000:
            raise ChaskiError("simulation did not converge (over two million steps); this is a bug")
        if agent in silenced or disp[agent].finished:
            continue
        if agent in stalled and stall_from <= now < stall_to:
            # paused: it takes this in when it goes on, in the order it came
            if kind == "tick":
                wakes[agent].discard(now)
                if stall_to in wakes[agent]:
                    continue
                wakes[agent].add(stall_to)
            push(stall_to, kind, agent, payload)
            continue
        if kind == "tick":
            wakes[agent].discard(now)
            call(agent, now, disp[agent].tick)
        elif kind == "msg":
            call(agent, now, disp[agent].on_message, payload)
        elif kind == "robot":
            act, token = payload
            if token == robot_token[agent] and robot_job[agent] is not None:
                timeline.append((now, f"{agent:>8} robot done with {act}"))
                call(agent, now, disp[agent].on_robot_done, act)
    for a in agents:
        gone = disp[a].declared_lost
        if gone is not None and a not in silenced:
            silenced.add(a)  # it stopped when the team declared it lost: it has left the run
            timeline.append((gone[1], f"{a:>8} declared lost by {gone[0]}: it stops"))
    live = [a for a in agents if a not in silenced]
    histories = {a: disp[a].history() for a in agents}
    ref = live[0] if live else agents[0]
    agree = all(histories[a] == histories[ref] for a in live) and all(
        all(histories[ref].get(e) == v for e, v in histories[a].items()) for a in silenced
    )
    failures = [disp[a].failure for a in live if disp[a].failure]
    completed = bool(live) and all(disp[a].done for a in live)
    reason = None
    if not completed:
        if failures:
            reason = failures[0]
        elif not live:
            reason = "every agent was silenced"
        else:
            pending = [table.events[x] for x in range(table.n) if table.events[x] not in histories[ref]]
            reason = f"timeout: the run was not over by t={horizon:g} (still pending: {', '.join(pending[:6])})"
    hist = histories[ref]
    assignments = {}
    for act in table.plan.activities:
        if act.start in hist:
            assignments[act.id] = hist[act.start][1]
    trace = Trace(table.plan.name, hist, assignments)
    for e, (t, a) in hist.items():
        timeline.append((t, f"{a:>8} executes {e}"))
    timeline.sort(key=lambda x: x[0])
    for th in jobs:
        th.join()  # a job still out after the end builds a successor nobody will use
    stats = {a: vars(disp[a].stats).copy() for a in agents}
    growth = {a: disp[a].growth_stats for a in agents} if config.grow is not None else {}
    logs = {a: list(disp[a].log) for a in agents}
    return SimResult(completed, reason, trace, agree, histories, stats, latency, logs, timeline, now, draws, growth)


def _default_horizon(table: CandidateTable, config: SimConfig) -> float:
    """Long enough for any execution the plan allows, plus room for detecting a lost agent."""
    bound = 0.0
    for act in table.plan.activities:
        bound += max(hi for _, hi in act.options.values())
    for c in table.plan.constraints:
        if math.isfinite(c.hi):
            bound = max(bound, c.hi)
        if math.isfinite(c.lo):
            bound += abs(c.lo)
    return 2 * bound + 10 * config.loss_timeout + 10.0
