"""The whole team in one process: one Dispatcher per agent, the PyBullet workcell as every robot.

``run_team(plan)`` runs the plan the way ``chaski launch --robot sim`` does, without DDS or
processes: the dispatchers' messages reach every peer after ``delay`` (less than the settle
interval, so the settle assumption holds), their robot commands become the workcell's motions
(real physics, the same ``Workcell`` the simulator node serves), and a motion that ends inside
its window is reported done to its dispatcher. Plan time 0 is world time ``lead``; everything
runs on the world clock, as fast as the machine steps it. A motion that ends outside its window
is reported as the robot's failure (as the agent node logs a failed goal) and never as done, so
the dispatchers fail on the missed deadline, with the robot's reason beside theirs.

    python -m chaski_sim.team PLAN [--slow ARM=FACTOR] [--settle-ms MS] [--trace FILE]

prints the timeline, who did the shared work, and the checks; exits 0 only if the plan completed,
its trace is valid and the world check passed.
"""

from __future__ import annotations

import argparse
import heapq
import itertools
import json
import math
import sys
import time as wall
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from chaski_core.compile import ica_map
from chaski_core.dispatch import CandidateTable, Dispatcher, Output, Policy, keep_most_candidates
from chaski_core.errors import ChaskiError, PlanError
from chaski_core.plan import Plan, load_plan
from chaski_core.protocol import EndActivity, FinishWindow, StartActivity
from chaski_core.trace import Trace, check_trace, trace_to_dict

from .workcell import Outcome, Workcell

__all__ = ["TeamResult", "main", "run_team", "shared_split"]


@dataclass
class TeamResult:
    """What a run produced: whether the plan completed (and why not), the trace, the robots' outcomes."""

    completed: bool  # every dispatcher done, all with one history
    reason: str | None
    trace: Trace  # the first agent's history
    outcomes: list[Outcome]
    world_check: dict[str, Any]
    slow: dict[str, float]
    sim_time: float  # plan time when the run ended
    wall_time: float
    timeline: list[tuple[float, str]] = field(default_factory=list)
    logs: dict[str, list[str]] = field(default_factory=dict)


def shared_split(plan: Plan, trace: Trace) -> dict[str, list[str]]:
    """Per agent, the activities with more than one option (the shared work) it executed, by the trace.

    Counted from the trace's events (who executed each activity's start and end), not from its
    assignments: an activity counts for an agent only if that agent executed both of its events."""
    out: dict[str, list[str]] = {a: [] for a in plan.agents}
    for act in plan.activities:
        if len(act.options) < 2:
            continue
        start, end = trace.events.get(act.start), trace.events.get(act.end)
        if start is not None and end is not None and start[1] == end[1] and start[1] in out:
            out[start[1]].append(act.id)
    return out


def run_team(
    plan: Plan,
    slow: Mapping[str, float] | None = None,
    settle: float = 0.5,
    delay: float = 0.01,
    horizon: float | None = None,
    table: CandidateTable | None = None,
    policy: Policy = keep_most_candidates,
) -> TeamResult:
    """Run ``plan`` with a dispatcher per agent and the simulated arms until every dispatcher is over.

    ``settle`` is the dispatchers' settle interval D (``chaski launch --settle-ms``), ``delay`` the
    one-way message delay (below D); ``horizon`` (plan time) ends a run that is not over by then as
    failed; ``table`` is the plan's compiled table (compiled here if not given), ``policy`` the
    dispatchers' claim policy. Raises ChaskiError only for bad arguments; a plan that cannot be carried out is a
    result with ``completed`` False and the reason."""
    if not (math.isfinite(settle) and settle > 0 and 0 <= delay < settle):
        raise ChaskiError(f"need a settle interval > 0 and a message delay in [0, settle); got D={settle}, delay={delay}")
    t0 = wall.perf_counter()
    wc = Workcell(plan, slow)  # first: a bad --slow or a plan without motions fails before the compile
    try:
        table = table if table is not None else CandidateTable.from_compiled(ica_map(plan))
        return _run(plan, table, wc, settle, delay, horizon, policy, t0)
    finally:
        wc.close()


def _run(
    plan: Plan,
    table: CandidateTable,
    wc: Workcell,
    settle: float,
    delay: float,
    horizon: float | None,
    policy: Policy,
    t0: float,
) -> TeamResult:
    agents = list(plan.agents)
    disp = {a: Dispatcher(table, a, settle=settle, policy=policy) for a in agents}
    lead = settle + 0.05  # world time of plan time 0: the dispatchers start before the epoch by more than D
    wc.plan_base = lead
    if horizon is None:
        horizon = 2 * sum(max(hi for _, hi in act.options.values()) for act in plan.activities) + 10.0
    queue: list[tuple[float, int, str, str, Any]] = []
    order = itertools.count()
    wakes: dict[str, set[float]] = {a: set() for a in agents}
    timeline: list[tuple[float, str]] = []
    outcomes: list[Outcome] = []
    robot_note: dict[str, str] = {}

    def plan_now() -> float:
        return wc.time - lead

    def handle(agent: str, out: Output, now: float) -> None:
        for msg in out.messages:
            for peer in agents:
                if peer != agent:
                    heapq.heappush(queue, (now + delay, next(order), "msg", peer, msg))
        instant = {c.activity for c in out.commands if isinstance(c, EndActivity)}  # begun and ended at once
        for cmd in out.commands:
            if isinstance(cmd, StartActivity):
                timeline.append(
                    (cmd.time, f"{agent:>6} starts {cmd.activity}, finish in [{cmd.finish_lo:.3f}, {cmd.finish_hi:.3f}]")
                )
                if cmd.activity in instant:
                    continue
                try:
                    wc.start(agent, cmd.activity, cmd.finish_lo + lead, cmd.finish_hi + lead, cmd.time + lead)
                except ChaskiError as exc:  # the node aborts such a goal: the robot failed, the plan goes on if it can
                    robot_note[cmd.activity] = f"on {agent}'s arm: cannot start: {exc}"
                    timeline.append((now, f"{agent:>6} robot FAILED to start {cmd.activity}: {exc}"))
            elif isinstance(cmd, FinishWindow):
                if wc.update_window(agent, cmd.activity, cmd.lo + lead, cmd.hi + lead):
                    timeline.append((now, f"{agent:>6} window of {cmd.activity} now [{cmd.lo:.3f}, {cmd.hi:.3f}]"))
            elif isinstance(cmd, EndActivity):
                timeline.append((cmd.time, f"{agent:>6} ends   {cmd.activity}"))
        if out.wake_at is not None and out.wake_at not in wakes[agent]:
            wakes[agent].add(out.wake_at)
            heapq.heappush(queue, (out.wake_at, next(order), "tick", agent, None))

    for a in agents:
        handle(a, disp[a].start(plan_now()), plan_now())
    while not all(d.finished for d in disp.values()) and plan_now() <= horizon:
        # every message, wake-up and robot report due by now, each at its own time
        while queue and queue[0][0] <= plan_now():
            when, _, kind, agent, payload = heapq.heappop(queue)
            d = disp[agent]
            if d.finished:
                continue
            if kind == "tick":
                wakes[agent].discard(when)
                handle(agent, d.tick(when), when)
            elif kind == "msg":
                handle(agent, d.on_message(payload, when), when)
            else:
                handle(agent, d.on_robot_done(payload, when), when)
        for o in wc.step():
            outcomes.append(o)
            timeline.append(
                (o.finish - lead, f"{o.agent:>6} robot {'done with' if o.success else 'FAILED'} {o.activity}: {o.message}")
            )
            if o.success:
                heapq.heappush(queue, (o.finish - lead, next(order), "robot", o.agent, o.activity))
            else:
                robot_note[o.activity] = f"on {o.agent}'s arm: {o.message}"
    for a in agents:
        entry = wc.runs.get(a)
        if entry is not None and not disp[a].done and wc.time > entry[1].hi:
            act, run = entry
            robot_note[act] = (
                f"on {a}'s arm: still moving at its window's end {run.hi - lead:.3f} (plan time); at its pace"
                f" (slow x{wc.slow[a]:g}) done at {run.expected_finish(wc.time) - lead:.3f}"
            )
        wc.cancel(a)
    ref = disp[agents[0]]
    hist = ref.history()
    agree = all(d.history() == hist for d in disp.values())
    trace = Trace(plan.name, hist, {act.id: hist[act.start][1] for act in plan.activities if act.start in hist})
    completed = all(d.done for d in disp.values()) and agree
    reason = None
    if not completed:
        said: dict[str, list[str]] = {}  # one line per distinct failure, with the agents that saw it
        for a, d in disp.items():
            if d.failure:
                said.setdefault(d.failure, []).append(a)
        failures = [f"{', '.join(who)}: {why}" for why, who in said.items()]
        if not agree:
            failures.append("the agents' histories differ")
        reason = "; ".join(failures) if failures else f"timeout: the run was not over by plan time {horizon:g}"
        if robot_note:
            reason += " (robot: " + "; ".join(f"{act} {why}" for act, why in robot_note.items()) + ")"
    for e, (t, a) in hist.items():
        timeline.append((t, f"{a:>6} executes {e}"))
    timeline.sort(key=lambda x: x[0])
    return TeamResult(
        completed,
        reason,
        trace,
        outcomes,
        wc.world_check(),
        dict(wc.slow),
        plan_now(),
        wall.perf_counter() - t0,
        timeline,
        {a: list(d.log) for a, d in disp.items()},
    )


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m chaski_sim.team``: one in-process run, its timeline and its checks."""
    from .node import parse_slow

    ap = argparse.ArgumentParser(prog="python -m chaski_sim.team", description=__doc__.split("\n\n")[0])
    ap.add_argument("plan", help="the chaski-plan/1 file (needs a motions section)")
    ap.add_argument("--slow", action="append", default=[], metavar="ARM=FACTOR", help="make an arm's motions FACTOR times slower")
    ap.add_argument("--settle-ms", type=float, default=500.0, help="the dispatchers' settle interval D (default 500)")
    ap.add_argument("--trace", metavar="FILE", help="write the chaski-trace/1 here")
    args = ap.parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        plan = load_plan(args.plan)
        slow = parse_slow(args.slow)
        wc = Workcell(plan, slow)
        for line in wc.out_of_reach():
            print(f"--slow: {line}")
        wc.close()
        r = run_team(plan, slow=slow, settle=args.settle_ms / 1000)
    except PlanError as exc:
        print(f"malformed plan\n{exc}", file=sys.stderr)
        return 2
    except ChaskiError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for t, line in r.timeline:
        if " executes " not in line:
            print(f"{t:8.3f} {line}")
    problems = check_trace(plan, r.trace) if r.completed else []
    split = shared_split(plan, r.trace)
    slowed = ", ".join(f"{a} x{f:g}" for a, f in r.slow.items() if f != 1) or "none"
    print(f"slow: {slowed}; shared work: " + "; ".join(f"{a} {len(v)} ({', '.join(v) or '-'})" for a, v in split.items()))
    print(
        f"{'completed' if r.completed else 'FAILED: ' + str(r.reason)}; {r.sim_time:.2f} s of plan time in {r.wall_time:.1f} s wall"
    )
    if r.completed:
        print(f"trace {'valid' if not problems else 'INVALID: ' + '; '.join(problems)}")
    print(f"world check {'passed' if r.world_check['ok'] else 'FAILED: ' + '; '.join(r.world_check['problems'])}")
    if args.trace:
        doc = trace_to_dict(r.trace, completed=r.completed, reason=r.reason, slow=r.slow)
        Path(args.trace).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return 0 if r.completed and not problems and r.world_check["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
