"""A call's work cut into slices (``chaski_core.dispatch.slices``) decides as the one long call did.

The truth is the dispatcher with slicing off (``WORK_SLICE`` past any call's work, so every call
does all of its work, as before the slices): the same simulated runs with every step a call of
its own must send the same messages and robot commands in the same order, end with the same
history, logs and counters; and so must a dispatcher fed the same inputs while its work is left
(they wait in its queue). With calls that take plan time, inputs come between the slices, and
the runs still complete, valid and agreed.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from outermost import OutermostCalls

from chaski_core import ica_map, parse_plan
from chaski_core import sim as sim_module
from chaski_core.dispatch import CandidateTable, Dispatcher, Output
from chaski_core.dispatch import slices as slices_module
from chaski_core.families import FAMILIES, generate
from chaski_core.protocol import Execution
from chaski_core.sim import SimConfig, simulate
from chaski_core.trace import check_trace

ROOT = Path(__file__).resolve().parent.parent
NETS = ((0.0, 0.0, 0.0), (0.005, 0.005, 0.0), (0.01, 0.02, 0.3))
UNSLICED = None  # calls not cut: every call does all of its work


def _docs() -> dict[str, dict[str, Any]]:
    docs = {"fig2": yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text())}
    for family in FAMILIES:
        for seed in (0, 3):
            doc = generate(family, seed)
            docs[doc["name"]] = doc
    return docs


@pytest.fixture(scope="module")
def compiled() -> dict[str, Any]:
    return {name: (parse_plan(doc), ica_map(parse_plan(doc))) for name, doc in _docs().items()}


class _Calls(OutermostCalls):
    """Every dispatcher ``simulate`` makes, with its outermost calls recorded: (name, args, output)."""

    def __init__(self) -> None:
        super().__init__(self._record)
        self.calls: dict[str, list[tuple[str, tuple[Any, ...], Output]]] = {}

    def _record(self, agent: str, name: str, args: tuple[Any, ...], out: Output) -> None:
        self.calls.setdefault(agent, []).append((name, args, out))


def _run(monkeypatch: pytest.MonkeyPatch, table: CandidateTable, cfg: SimConfig, work_slice: int | None) -> tuple[Any, _Calls]:
    rec = _Calls()
    with monkeypatch.context() as m:
        m.setattr(slices_module, "WORK_SLICE", work_slice)
        m.setattr(sim_module, "Dispatcher", rec.factory)
        result = simulate(table, cfg)
    return result, rec


def _stream(calls: list[tuple[str, tuple[Any, ...], Output]]) -> tuple[list[Any], list[Any]]:
    """The messages sent and the robot commands given, each in order (two channels: which of a
    message and a command of one instant comes first depends on where the calls stop)."""
    return [m for _, _, out in calls for m in out.messages], [c for _, _, out in calls for c in out.commands]


def _cases() -> Iterator[tuple[str, int, tuple[float, float, float], str]]:
    timings = ("uniform", "low", "high", "ends")
    for i, name in enumerate(sorted(_docs())):
        for j, net in enumerate(NETS):
            yield name, 1 + (i + j) % 3, net, timings[(i + j) % 4]


def test_runs_with_every_step_a_call_decide_as_runs_with_one_long_call_each(
    monkeypatch: pytest.MonkeyPatch, compiled: dict[str, Any]
) -> None:
    sliced_calls = 0
    for name, seed, (delay, jitter, dup), timing in _cases():
        cfg = SimConfig(seed=seed, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing)
        whole, a = _run(monkeypatch, CandidateTable.from_compiled(compiled[name][1]), cfg, UNSLICED)
        cut, b = _run(monkeypatch, CandidateTable.from_compiled(compiled[name][1]), cfg, 1)
        case = (name, seed, delay, timing)
        # slicing off: no call left work behind it
        assert not any(
            out.wake_at is not None and out.wake_at <= args[-1] for calls in a.calls.values() for _, args, out in calls
        )
        for agent in a.calls:
            assert _stream(b.calls[agent]) == _stream(a.calls[agent]), (case, agent)
        assert (cut.completed, cut.reason, cut.histories, cut.logs, cut.stats) == (
            whole.completed,
            whole.reason,
            whole.histories,
            whole.logs,
            whole.stats,
        ), case
        sliced_calls += sum(len(b.calls[x]) - len(a.calls[x]) for x in a.calls)
    assert sliced_calls > 1000  # the work was cut indeed: many more calls, each a step


def test_inputs_that_come_while_work_is_left_wait_for_it_and_are_taken_in_their_order(
    monkeypatch: pytest.MonkeyPatch, compiled: dict[str, Any]
) -> None:
    """Each agent's inputs of a recorded run (slicing off) fed to a fresh dispatcher cut into single
    steps: every input of one instant as soon as the last call returned, work left or not (ticks
    only once the work is over: a wake-up is a call, not an input); what is left is run at the end
    of the instant. Its outputs, in order, and its end state are the recorded ones."""
    queued = 0
    for name, seed, (delay, jitter, dup), timing in _cases():
        if delay:
            continue  # with no delay, messages arrive at the instant they are sent: inputs pile up
        cfg = SimConfig(seed=seed, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing)
        _, a = _run(monkeypatch, CandidateTable.from_compiled(compiled[name][1]), cfg, UNSLICED)
        table = CandidateTable.from_compiled(compiled[name][1])
        with monkeypatch.context() as m:
            m.setattr(slices_module, "WORK_SLICE", 1)
            for agent, (args, kwargs, _) in a.made.items():
                d = Dispatcher(table, *args[1:], **kwargs)
                outs: list[Output] = []

                def drain(now: float, d: Dispatcher = d, outs: list[Output] = outs) -> None:
                    while d.slices.busy or (outs and outs[-1].wake_at is not None and outs[-1].wake_at <= now):
                        outs.append(d.tick(now))

                calls = a.calls[agent]
                for i, (kind, args_i, _) in enumerate(calls):
                    now = args_i[-1]
                    if kind in ("start", "tick"):
                        drain(now)
                    elif d.slices.busy:
                        queued += 1
                    outs.append(getattr(d, kind)(*args_i))
                    if i + 1 == len(calls) or calls[i + 1][1][-1] != now:
                        drain(now)
                case = (name, seed, timing, agent)
                assert _stream([("", (), out) for out in outs]) == _stream(calls), case
                whole = a.made[agent][2]
                assert (d.history(), d.log, vars(d.stats)) == (whole.history(), whole.log, vars(whole.stats)), case
    assert queued > 50  # inputs did come while work was left, and waited


def test_calls_that_take_plan_time_let_inputs_come_between_slices_and_runs_still_complete(
    monkeypatch: pytest.MonkeyPatch, compiled: dict[str, Any]
) -> None:
    """Every call that leaves work takes 0.5 ms of plan time (``SimConfig.call_time``) and does a
    few steps: messages and robot reports arrive between the slices of one tick's work and wait.
    Every run completes with a valid trace that every agent holds."""
    waited = 0
    for name, seed, (delay, jitter, dup), timing in _cases():
        plan, c = compiled[name]
        cfg = SimConfig(seed=seed, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing, call_time=0.0005)
        result, rec = _run(monkeypatch, CandidateTable.from_compiled(c), cfg, 20_000)
        case = (name, seed, delay, timing)
        assert result.completed and result.agents_agree, (case, result.reason)
        assert check_trace(plan, result.trace) == [], case
        for calls in rec.calls.values():
            # a call that came while work was left: the one before it asked to be called at once
            waited += sum(
                1
                for prev, cur in itertools.pairwise(calls)
                if cur[0] != "tick" and prev[2].wake_at is not None and prev[2].wake_at <= prev[1][-1]
            )
    assert waited > 20  # inputs did come between slices


def test_work_finished_by_a_later_call_asks_for_a_tick_at_once_for_what_fell_due_meanwhile(
    monkeypatch: pytest.MonkeyPatch, compiled: dict[str, Any]
) -> None:
    """The work of the tick at 0 (the epoch executed, the next claim made, for D later) finished
    by calls at 0.35, as a node whose calls went on late would: what fell due in between (that
    claim, the heartbeat at 0.3) is still to be done, so the last call asks to be called again at
    once, and the next call does it."""
    monkeypatch.setattr(slices_module, "WORK_SLICE", 1)
    d = Dispatcher(CandidateTable.from_compiled(compiled["fig2"][1]), "left", settle=0.05, heartbeat=0.5)
    out = d.start(-0.2)
    while out.wake_at is not None and out.wake_at <= -0.2:
        out = d.tick(-0.2)
    assert d.claims.next_heartbeat == pytest.approx(0.3)
    out = d.tick(0.0)
    assert out.wake_at == 0.0 and d.slices.busy  # work left
    while d.slices.busy:
        out = d.tick(0.35)
    assert d.history()["s"] == (0.0, "left")
    due = [p[0][0] for p in d.claims.pending if p[0][0] <= 0.35]
    assert due == [pytest.approx(0.05)]  # my next claim, made by that work
    assert out.wake_at == 0.35
    sent = list(d.tick(0.35).messages)
    while d.slices.busy:
        sent += d.tick(0.35).messages
    assert not [p for p in d.claims.pending if p[0][0] <= 0.35]
    assert any(type(m).__name__ == "Heartbeat" for m in sent)


def test_a_message_that_comes_while_work_is_left_is_taken_after_it_as_after_the_long_call(
    monkeypatch: pytest.MonkeyPatch, compiled: dict[str, Any]
) -> None:
    """A peer's Execution of the epoch comes while this agent's tick at 0 is still executing its own
    grant of it: taken at once, it would be applied first (the claim looks missed: its time is
    resolved already) and the grant then rejected. It waits, so the agent ends as one whose long
    call ran first: the epoch its own, the peer's message a divergence, logged."""
    table = CandidateTable.from_compiled(compiled["fig2"][1])
    ends = []
    for work_slice in (UNSLICED, 1):
        monkeypatch.setattr(slices_module, "WORK_SLICE", work_slice)
        d = Dispatcher(table, "left", settle=0.05)
        out = d.start(-0.2)
        while out.wake_at is not None and out.wake_at <= -0.2:
            out = d.tick(-0.2)
        out = d.tick(0.0)
        assert d.slices.busy == (work_slice == 1) and ("s" in d.history()) == (work_slice == UNSLICED)
        msg = Execution("right", table.plan_hash, "s", 0.0, "right")
        out = d.on_message(msg, 0.0)
        while out.wake_at is not None and out.wake_at <= 0.0:
            out = d.tick(0.0)
        ends.append((d.history(), d.log, vars(d.stats)))
    assert ends[0][0]["s"] == (0.0, "left") and ends[0][2]["divergences"] == 1
    assert ends[1] == ends[0]
