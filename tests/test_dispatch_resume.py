"""A dispatcher restarted midway (``Dispatcher.resume``) rejoins its team and decides as it would have.

An in-process team on a simulated network (delay < D): agent c is replaced, while its robot is idle
or while it runs an activity (the robot goes on and reports to the new dispatcher), by a fresh
dispatcher resumed from the executions broadcast so far and the messages it heard just before. Independent truths: the completed trace is valid by ``check_trace``, every agent holds the
same history, and it equals the history of the same run without the restart (the run is
deterministic: robots finish at their window's low end).
"""

from __future__ import annotations

import heapq
from pathlib import Path
from typing import Any

import pytest

from chaski_core.compile import ica_map
from chaski_core.dispatch import CandidateTable, Dispatcher, Output
from chaski_core.errors import ChaskiError
from chaski_core.plan import load_plan
from chaski_core.protocol import Claim, Execution, LossClaim, StartActivity
from chaski_core.trace import Trace, check_trace

ROOT = Path(__file__).resolve().parent.parent
PLAN = load_plan(ROOT / "plans" / "three_agents_resume.yaml")
TABLE = CandidateTable.from_compiled(ica_map(PLAN))
D, DELAY = 0.05, 0.01


def run(
    restart_at: float | None = None, seq_base: int = 10**9, busy: bool = False
) -> tuple[dict[str, Dispatcher], list[tuple[float, str, Any]]]:
    """Run the team to the end; with ``restart_at`` replace c by a resumed dispatcher at that time
    (``busy``: c's robot is then running an activity; the log gets the goal the old c sent it and
    the one the new c would re-attach to)."""
    disp = {a: Dispatcher(TABLE, a, settle=D, heartbeat=0.5, loss_timeout=2.0) for a in TABLE.agents}
    queue: list[tuple[float, int, str, str, Any]] = []
    sent: list[Execution] = []  # every Execution broadcast: what the peers' transient-local topic keeps
    heard: dict[str, list[tuple[float, object]]] = {a: [] for a in TABLE.agents}
    log: list[tuple[float, str, Any]] = []
    commanded: dict[str, StartActivity] = {}  # per agent, the last goal its robot was sent
    n = 0

    def push(t: float, kind: str, agent: str, payload: Any) -> None:
        nonlocal n
        n += 1
        heapq.heappush(queue, (t, n, kind, agent, payload))

    def handle(agent: str, out: Output, now: float) -> None:
        for msg in out.messages:
            log.append((now, agent, msg))
            if isinstance(msg, Execution):
                sent.append(msg)
            for peer in TABLE.agents:
                if peer != agent:
                    push(now + DELAY, "msg", peer, msg)
        for cmd in out.commands:
            if isinstance(cmd, StartActivity) and cmd.finish_hi > cmd.time:
                commanded[agent] = cmd
                push(max(cmd.finish_lo, now), "robot", agent, cmd.activity)
        if out.wake_at is not None:
            push(out.wake_at, "tick", agent, None)

    for a in TABLE.agents:
        handle(a, disp[a].start(-2 * D), -2 * D)
    if restart_at is not None:
        push(restart_at, "restart", "c", None)
    while queue and not all(d.finished for d in disp.values()):
        now, _, kind, agent, payload = heapq.heappop(queue)
        d = disp[agent]
        if kind == "tick":
            handle(agent, d.tick(now), now)
        elif kind == "msg":
            heard[agent].append((now, payload))
            handle(agent, d.on_message(payload, now), now)
        elif kind == "robot":
            handle(agent, d.on_robot_done(payload, now), now)
        elif kind == "restart":
            assert (d.running is not None) == busy, "the test restarts c while its robot is busy, or idle"
            fresh = Dispatcher(TABLE, "c", settle=D, heartbeat=0.5, loss_timeout=2.0)
            through = now - D  # every execution up to here has reached every live agent
            history = [m for m in sent if m.time <= through]
            recent = [m for t, m in heard["c"] if t >= now - 2 * D]
            disp["c"] = fresh
            queue[:] = [q for q in queue if not (q[3] == "c" and q[2] == "tick")]  # the old one's wake-ups
            heapq.heapify(queue)
            log.append((now, "c", "restart"))
            out = fresh.resume(history, through, now, seq_base, recent)
            if busy:  # the robot's result, pushed for the old c, reaches the new one
                log.append((now, "c", ("goals", commanded["c"], fresh.robot_goal())))
            handle("c", out, now)
    return disp, log


def _trace(d: Dispatcher) -> Trace:
    hist = d.history()
    return Trace(PLAN.name, hist, {a.id: hist[a.start][1] for a in PLAN.activities if a.start in hist})


def test_resumed_dispatcher_decides_like_the_original() -> None:
    plain, _ = run()
    base = plain["c"].history()
    restart = base["survey.end"][0] + 1.0  # c idle: survey over, inspect not yet started
    assert base["inspect.start"][0] > restart + 1.0
    disp, log = run(restart)
    assert all(d.done and d.failure is None for d in disp.values()), [d.failure for d in disp.values()]
    hist = disp["a"].history()
    assert all(d.history() == hist for d in disp.values())
    assert check_trace(PLAN, _trace(disp["c"])) == []
    assert hist == base  # the restart changed nothing the team decided
    after = [e for e, (t, who) in hist.items() if who == "c" and t > restart]
    assert "inspect.start" in after and "inspect.end" in after
    # the resumed c's claims were taken by the peers, not dropped as duplicates of the old c's
    claims = [m for t, who, m in log if who == "c" and isinstance(m, Claim) and t > restart]
    assert claims and all(m.seq > 10**9 for m in claims)
    assert all(d.stats.divergences == 0 for d in disp.values())


def test_resumed_while_its_robot_runs_re_attaches_to_the_goal_and_decides_like_the_original() -> None:
    """c restarted mid-survey: the resumed dispatcher knows the goal its robot runs (activity, start,
    promised window) as the old one commanded it, takes the robot's result and ends as the team
    would have without the restart."""
    plain, _ = run()
    base = plain["c"].history()
    restart = (base["survey.start"][0] + base["survey.end"][0]) / 2
    assert restart - D > base["survey.start"][0] + DELAY  # its start is in the recovered history
    disp, log = run(restart, busy=True)
    (sent, resumed), *_ = [m[1:] for t, who, m in log if who == "c" and isinstance(m, tuple) and m[0] == "goals"]
    assert sent.activity == "survey" and resumed == sent
    assert all(d.done and d.failure is None for d in disp.values()), [d.failure for d in disp.values()]
    assert all(d.history() == base for d in disp.values())
    assert check_trace(PLAN, _trace(disp["c"])) == []
    assert disp["c"].robot_goal() is None  # idle at the end


def test_colliding_sequence_numbers_would_be_dropped() -> None:
    """The reason for ``seq_base``: the peers drop a resumed c's claims that reuse old numbers."""
    disp, _ = run(run()[0]["c"].history()["survey.end"][0] + 1.0, seq_base=1)
    assert any(d.stats.duplicates > 0 for a, d in disp.items() if a != "c")


def test_resume_applies_recovered_loss_claims() -> None:
    d = Dispatcher(TABLE, "a", settle=D, heartbeat=0.5, loss_timeout=2.0)
    history: list[Execution | LossClaim] = [
        Execution("b", TABLE.plan_hash, "s", 0.0, "a"),
        LossClaim("b", TABLE.plan_hash, 3, 0.5, "c"),
    ]
    d.resume(history, 1.0, 1.05, 10**9)
    assert d.lost == {"c"}
    assert d.failure is not None and "agent c lost" in d.failure  # no candidate finishes without c


def test_resume_skips_a_loss_claim_the_named_agents_later_work_refutes() -> None:
    """c executed s at 0.48, claimed after b's claim that c is lost at 0.5 was made: at the team
    that claim was void (``refuting_execution``), so it is in the recovered history too."""
    d = Dispatcher(TABLE, "a", settle=D, heartbeat=0.5, loss_timeout=2.0)
    history: list[Execution | LossClaim] = [
        Execution("c", TABLE.plan_hash, "s", 0.48, "c"),
        LossClaim("b", TABLE.plan_hash, 3, 0.5, "c"),
    ]
    d.resume(history, 1.0, 1.05, 10**9)
    assert d.lost == set() and d.failure is None


def test_resume_refuses_bad_input() -> None:
    d = Dispatcher(TABLE, "a", settle=D, heartbeat=0.5, loss_timeout=2.0)
    with pytest.raises(ChaskiError, match="sequence base"):
        d.resume([], 1.0, 1.0, 0)
    bad = [Execution("b", TABLE.plan_hash, "s", 0.0, "a"), Execution("c", TABLE.plan_hash, "s", 0.5, "a")]
    d.resume(bad, 1.0, 1.05, 10**9)
    assert d.failure is not None and "disagrees on s" in d.failure
    d2 = Dispatcher(TABLE, "a", settle=D, heartbeat=0.5, loss_timeout=2.0)
    d2.resume([Execution("b", TABLE.plan_hash, "nope", 0.0, "a")], 1.0, 1.05, 10**9)
    assert d2.failure is not None and "cannot apply" in d2.failure
    started = Dispatcher(TABLE, "a", settle=D, heartbeat=0.5, loss_timeout=2.0)
    started.start(-2 * D)
    started.tick(0.0)
    with pytest.raises(ChaskiError, match="fresh dispatcher"):
        started.resume([], 1.0, 1.05, 10**9)
