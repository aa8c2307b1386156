"""A dispatcher that grows its drawn table (chaski_core.dispatch.grow) against brute force and the plan's semantics.

The truth is the brute force's (tests/brute.py, independent of chaski_core): after a switch, the
live candidates are the plan's components that agree with the history and are still possible
at the switch (every event not yet executed can come then or later); a run that grows is valid
by the plan's own constraints (``check_trace``) and every agent holds the same history.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import brute
import numpy as np
import pytest

from chaski_core import parse_plan
from chaski_core.diagram import decision_diagram
from chaski_core.dispatch import CandidateTable
from chaski_core.dispatch import grow as grow_module
from chaski_core.dispatch.grow import GrowingDispatcher, Growth, component_key
from chaski_core.errors import ChaskiError
from chaski_core.families import generate
from chaski_core.sample import sampled_components
from chaski_core.sim import SimConfig, simulate
from chaski_core.trace import check_trace

INF = float("inf")


_FEASIBLE: dict[str, list[Any]] = {}


def _feasible(name: str, doc: dict[str, Any]) -> list[Any]:
    if name not in _FEASIBLE:
        _FEASIBLE[name] = brute.feasible_components(doc)
    return _FEASIBLE[name]


def _possible(doc: dict[str, Any], history: dict[str, tuple[float, str]], now: float, slack: float) -> set[Any]:
    """The components (keys) the plan allows after ``history`` with nothing more executed before
    ``now``, by brute force, each executed time widened by ``slack`` either way."""
    plan = parse_plan(doc)
    epoch = brute.epoch_of(doc)
    t0 = history[epoch][0]
    events = brute.events_of(doc)
    out = set()
    acts = [a.id for a in plan.activities]
    for assignment, orders in _feasible(doc["name"], doc):
        if any(plan.owner[e] is not None and assignment[plan.owner[e]] != who for e, (_, who) in history.items()):
            continue
        cons = brute.component_constraints(doc, assignment, orders)
        for e in events:
            if e == epoch:
                continue
            if e in history:
                t = history[e][0] - t0
                cons.append((epoch, e, t - slack, t + slack))
            else:
                cons.append((epoch, e, now - t0 - slack, INF))
        if brute.consistent(events, cons):
            out.add(component_key(acts, assignment, orders))
    return out


def _recording(monkeypatch: pytest.MonkeyPatch) -> list[tuple[float, dict[str, tuple[float, str]], set[Any]]]:
    """Every switch made: its time, the history then and the successor's live candidates (keys)."""
    seen: list[tuple[float, dict[str, tuple[float, str]], set[Any]]] = []
    enter = GrowingDispatcher._enter

    def spy(self: GrowingDispatcher, succ: Any, old: Any, point: float, switch: float) -> bool:
        ok = enter(self, succ, old, point, switch)
        if ok:
            keys = grow_module._keys_of(succ.state.table)
            seen.append((switch, succ.state.history(), {keys[k] for k in range(len(keys)) if succ.state.alive[k]}))
        return ok

    monkeypatch.setattr(GrowingDispatcher, "_enter", spy)
    return seen


EXACT = [("paper", 8), ("paper", 5), ("random", 3), ("three", 7), ("milestones", 1), ("tight", 6)]


@pytest.mark.parametrize(("family", "seed"), EXACT, ids=[f"{f}-{s}" for f, s in EXACT])
def test_grown_to_every_agreeing_component_the_live_set_is_the_brute_force_one(
    monkeypatch: pytest.MonkeyPatch, family: str, seed: int
) -> None:
    doc = generate(family, seed)
    plan = parse_plan(doc)
    comps = sampled_components(decision_diagram(plan), 1)
    table = CandidateTable.from_components(comps)
    seen = _recording(monkeypatch)
    for sim_seed, timing in ((1, "uniform"), (2, "high")):
        seen.clear()
        res = simulate(table, SimConfig(seed=sim_seed, robot_timing=timing, grow=Growth(extra=10**6, lead=0.3)), comps)
        assert res.completed and res.agents_agree, res.reason
        assert check_trace(plan, res.trace) == []
        assert seen, "no switch was made"
        for switch, history, live in seen:
            # an execution at a bound is exact only up to float sums: the truth is taken both ways
            assert _possible(doc, history, switch, 1e-9) <= live <= _possible(doc, history, switch, 1e-5), (switch, history)


STRESS = [
    (family, seed, n, extra, timing)
    for family, seeds in (
        ("paper", (4, 8, 11)),
        ("milestones", (1, 6, 8)),
        ("three", (1, 6, 7)),
        ("tight", (2, 4, 6)),
        ("concurrent", (4, 8, 9)),
        ("random", (3, 5, 7)),
    )
    for seed in seeds
    for n, extra, timing in ((1, 2, "uniform"), (2, 4, "ends"), (1, 3, "high"), (3, 1, "low"))
]


@pytest.mark.parametrize(
    ("family", "seed", "n", "extra", "timing"), STRESS, ids=[f"{f}-{s}-n{n}-m{m}-{t}" for f, s, n, m, t in STRESS]
)
def test_a_run_that_grows_few_at_a_time_is_valid_and_agreed(family: str, seed: int, n: int, extra: int, timing: str) -> None:
    doc = generate(family, seed)
    plan = parse_plan(doc)
    dg = decision_diagram(plan)
    if not dg.components_feasible:
        pytest.skip("infeasible plan")
    comps = sampled_components(dg, n)
    table = CandidateTable.from_components(comps)
    config = SimConfig(
        seed=seed, delay=0.01, jitter=0.02, duplicate=0.1, robot_timing=timing, grow=Growth(extra=extra, lead=0.2, seed=seed)
    )
    res = simulate(table, config, comps)
    assert res.completed and res.agents_agree, res.reason
    assert check_trace(plan, res.trace) == []
    for g in res.growth.values():
        assert g.late_builds == 0  # the simulation builds between calls


def test_every_agent_draws_and_builds_the_same_successor_on_its_own(monkeypatch: pytest.MonkeyPatch) -> None:
    doc = generate("random", 3)
    plan = parse_plan(doc)
    comps = sampled_components(decision_diagram(plan), 2)
    table = CandidateTable.from_components(comps)
    seen = _recording(monkeypatch)
    alone = GrowingDispatcher.__init__

    def unshared(self: GrowingDispatcher, *args: Any, **kwargs: Any) -> None:
        alone(self, *args, **kwargs)
        self.shared = None  # each agent draws and compiles its own successor

    monkeypatch.setattr(GrowingDispatcher, "__init__", unshared)
    res = simulate(table, SimConfig(seed=4, grow=Growth(extra=20, lead=0.3)), comps)
    assert res.completed and res.agents_agree, res.reason
    by_time: dict[float, list[set[Any]]] = {}
    for switch, _, live in seen:
        by_time.setdefault(switch, []).append(live)
    assert by_time and all(len(v) == len(plan.agents) and all(x == v[0] for x in v) for v in by_time.values())


def test_growth_settings_are_checked() -> None:
    for bad in ({"extra": 0}, {"lead": 0.0}, {"lead": INF}):
        with pytest.raises(ChaskiError):
            Growth(**bad)
    doc = generate("paper", 5)
    comps = sampled_components(decision_diagram(parse_plan(doc)), 3)
    table = CandidateTable.from_components(comps)
    with pytest.raises(ChaskiError, match="components"):
        simulate(table, SimConfig(grow=Growth()))
    agent = parse_plan(doc).agents[0]
    with pytest.raises(ChaskiError, match="does not resume"):
        GrowingDispatcher(comps, agent, Growth(), table).resume([], 0.0, 0.0, 1)
    with pytest.raises(ChaskiError, match="candidates"):
        GrowingDispatcher(sampled_components(decision_diagram(parse_plan(doc)), 2), agent, Growth(), table)


def test_a_growth_point_is_taken_once_its_instant_is_resolved() -> None:
    # found by the stress (--grow 2,3): a growth point taken while the claims of its instant were
    # still being resolved, a slice a call, missed A5.start at 8.22, which its robot had been
    # commanded; the switch then dropped it and the run died at A5.start's deadline
    doc = generate("random", 3)
    plan = parse_plan(doc)
    comps = sampled_components(decision_diagram(plan), 2)
    table = CandidateTable.from_components(comps)
    res = simulate(table, SimConfig(seed=1, robot_timing="low", grow=Growth(extra=3, lead=0.2, seed=1)), comps)
    assert res.completed and res.agents_agree, res.reason
    assert check_trace(plan, res.trace) == []
    starts = {a for _, line in res.timeline if " starts " in line for a in [line.split()[2]]}
    assert starts == {a.id for a in plan.activities}
    assert all(sum(1 for _, line in res.timeline if f"executes {a.id}.start" in line) == 1 for a in plan.activities)


@pytest.mark.parametrize(("family", "seed"), [("paper", 5), ("concurrent", 8), ("three", 7)])
def test_a_dispatcher_that_has_nothing_to_grow_decides_as_the_plain_one(family: str, seed: int) -> None:
    # every component drawn: each growth point finds nothing new, so the run is the plain one's
    doc = generate(family, seed)
    plan = parse_plan(doc)
    dg = decision_diagram(plan)
    comps = sampled_components(dg, dg.components_feasible)
    table = CandidateTable.from_components(comps)
    for timing in ("uniform", "ends"):
        base = SimConfig(seed=3, delay=0.01, jitter=0.02, duplicate=0.2, robot_timing=timing)
        plain = simulate(table, base)
        grown = simulate(table, replace(base, grow=Growth(extra=5, lead=0.2)), comps)
        assert plain.completed and grown.completed
        assert grown.histories == plain.histories and grown.logs == plain.logs and grown.stats == plain.stats
        assert all(g.switches == 0 and g.nothing_new > 0 for g in grown.growth.values())


THREADED = [("paper", 8, 1, 2), ("milestones", 6, 2, 4), ("three", 7, 1, 3), ("tight", 4, 3, 1), ("random", 5, 1, 2)]


@pytest.mark.parametrize(("family", "seed", "n", "extra"), THREADED, ids=[f"{f}-{s}" for f, s, _, _ in THREADED])
def test_jobs_run_on_threads_beside_the_calls_decide_as_jobs_run_between_them(
    monkeypatch: pytest.MonkeyPatch, family: str, seed: int, n: int, extra: int
) -> None:
    """As the ROS node runs them: each build and sync on a thread while the calls go on, slow enough
    that switches wait for them; the histories, logs and growth are those of jobs run between calls."""
    plan = parse_plan(generate(family, seed))
    comps = sampled_components(decision_diagram(plan), n)
    table = CandidateTable.from_components(comps)
    # each slice of work a call of its own, 1 ms apart (``SimConfig.call_time``), as the node's
    # executor runs them: jobs are handed out between a switch's steps too
    grow = Growth(extra=extra, lead=0.2, seed=seed)
    base = SimConfig(seed=seed, delay=0.01, jitter=0.02, duplicate=0.1, robot_timing="ends", grow=grow, call_time=0.001)
    between = simulate(table, base, comps)
    build, sync = GrowingDispatcher._build_successor, GrowingDispatcher._apply_sync

    def slow_build(self: GrowingDispatcher, due: Any) -> None:
        time.sleep(0.05)  # far longer than the calls up to the switch take: it waits for the job
        build(self, due)

    def slow_sync(due: Any, inputs: Any) -> None:
        time.sleep(0.005)
        sync(due, inputs)

    monkeypatch.setattr(GrowingDispatcher, "_build_successor", slow_build)
    monkeypatch.setattr(GrowingDispatcher, "_apply_sync", staticmethod(slow_sync))
    handed, enter = GrowingDispatcher.build_job, GrowingDispatcher._enter
    beside: list[str] = []

    def watched_job(self: GrowingDispatcher) -> Any:
        job = handed(self)
        if job is not None and self._phase is not None:
            beside.append(f"a job handed out in the switch's phase {self._phase}")
        return job

    def watched_enter(self: GrowingDispatcher, *args: Any) -> bool:
        if self._job is not None and not self._job.is_set():
            beside.append("the hand-over beside a job still running")
        return enter(self, *args)

    monkeypatch.setattr(GrowingDispatcher, "build_job", watched_job)
    monkeypatch.setattr(GrowingDispatcher, "_enter", watched_enter)
    threaded = simulate(table, replace(base, grow_threads=True), comps)
    assert beside == []  # a job and a switch's step never touch the successor at once
    assert between.completed and threaded.completed and threaded.agents_agree, threaded.reason
    assert check_trace(plan, threaded.trace) == []
    assert threaded.histories == between.histories and threaded.logs == between.logs
    for a, g in threaded.growth.items():
        h = between.growth[a]
        assert (g.switches, g.added, g.abandoned, g.nothing_new) == (h.switches, h.added, h.abandoned, h.nothing_new)
        assert g.switches > 0 and h.late_builds == 0
    assert sum(g.late_builds for g in threaded.growth.values()) > 0  # switches did wait for the jobs


@pytest.mark.parametrize("threads", [False, True])
def test_a_job_that_fails_once_is_built_again_by_the_switch_and_the_run_is_unchanged(
    monkeypatch: pytest.MonkeyPatch, threads: bool
) -> None:
    """A job that raises at one agent only (no room, say) must not leave it on the old table while
    its peers switch: the switch's first call builds the successor again."""
    plan = parse_plan(generate("paper", 8))
    comps = sampled_components(decision_diagram(plan), 1)
    table = CandidateTable.from_components(comps)
    config = SimConfig(seed=8, grow=Growth(extra=3, lead=0.2), grow_threads=threads)
    clean = simulate(table, config, comps)
    grown, failing = GrowingDispatcher._grown, {plan.agents[0]: 1}

    def once(self: GrowingDispatcher, due: Any) -> Any:
        if failing.get(self.current.config.agent, 0) > 0:
            failing[self.current.config.agent] -= 1
            raise MemoryError("no room for the successor")
        return grown(self, due)

    monkeypatch.setattr(GrowingDispatcher, "_grown", once)
    res = simulate(table, config, comps)
    assert res.completed and res.agents_agree, res.reason
    assert check_trace(plan, res.trace) == [] and res.histories == clean.histories
    first = res.growth[plan.agents[0]]
    assert first.failed_jobs == 1 and first.late_builds >= 1  # the rebuild (on threads, waits too)
    assert any(
        "the successor's job failed (MemoryError: no room for the successor); the switch builds it again" in line
        for line in res.logs[plan.agents[0]]
    )
    for a, g in res.growth.items():
        assert g.switch_times == clean.growth[a].switch_times and g.switches > 0


def test_a_successor_that_cannot_be_built_at_all_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    plan = parse_plan(generate("paper", 8))
    comps = sampled_components(decision_diagram(plan), 1)

    def broken(self: GrowingDispatcher, due: Any) -> None:
        raise MemoryError("no room for the successor")

    monkeypatch.setattr(GrowingDispatcher, "_grown", broken)
    with pytest.raises(
        ChaskiError, match=r"agent \w+: the grown table due at [0-9.]+ \(growth point [0-9.]+\) could not be built: MemoryError"
    ):
        simulate(CandidateTable.from_components(comps), SimConfig(seed=8, grow=Growth(extra=3, lead=0.2)), comps)


def _builds(monkeypatch: pytest.MonkeyPatch) -> list[tuple[dict[str, tuple[float, str]], list[Any]]]:
    """Every successor's table built: the growth point's history and the table's components."""
    seen: list[tuple[dict[str, tuple[float, str]], list[Any]]] = []
    grown = GrowingDispatcher._grown

    def spy(self: GrowingDispatcher, due: Any) -> Any:
        got = grown(self, due)
        if got is not None:
            seen.append((dict(due.history), [(c.agents, dict(c.orders)) for c in got[1].comps]))
        return got

    monkeypatch.setattr(GrowingDispatcher, "_grown", spy)
    return seen


@pytest.mark.parametrize(("family", "seed"), EXACT, ids=[f"{f}-{s}" for f, s in EXACT])
def test_a_table_grown_with_the_window_witnesses_offers_every_exact_window_of_its_growth_point(
    monkeypatch: pytest.MonkeyPatch, family: str, seed: int
) -> None:
    """One drawn, one more at random per growth point, and the witnesses: the grown table's hull at
    the growth point is, for every event not executed, the brute force's over every component."""
    doc = generate(family, seed)
    plan = parse_plan(doc)
    comps = sampled_components(decision_diagram(plan), 1)
    seen = _builds(monkeypatch)
    grow = Growth(extra=1, lead=0.2, witnesses=True)
    res = simulate(CandidateTable.from_components(comps), SimConfig(seed=seed, grow=grow), comps)
    assert res.completed and res.agents_agree, res.reason
    assert seen
    every = _feasible(doc["name"], doc)
    for history, table in seen:
        # an execution at a bound is exact only up to float sums: 1e-9 of slack on the executed times
        truth, got = brute.hull(doc, every, history, 1e-9), brute.hull(doc, table, history, 1e-9)
        assert truth is not None and got is not None
        for e in plan.events:
            if e not in history:
                assert got[e] == pytest.approx(truth[e], abs=1e-6), (e, history)


def test_without_the_witnesses_a_table_grown_one_at_a_time_misses_exact_windows(monkeypatch: pytest.MonkeyPatch) -> None:
    doc = generate("paper", 8)
    plan = parse_plan(doc)
    comps = sampled_components(decision_diagram(plan), 1)
    seen = _builds(monkeypatch)
    config = SimConfig(seed=8, grow=Growth(extra=1, lead=0.2))  # no witnesses, the default
    assert simulate(CandidateTable.from_components(comps), config, comps).completed
    every = _feasible(doc["name"], doc)
    missed = 0
    for history, table in seen:
        truth, got = brute.hull(doc, every, history, 1e-9), brute.hull(doc, table, history, 1e-9)
        assert truth is not None and got is not None
        missed += sum(got[e] != pytest.approx(truth[e], abs=1e-6) for e in plan.events if e not in history)
    assert missed > 0  # what the witnesses give: the test above fails without them


LOSSES = [
    ("random", 1, "A1.start", "third"),
    ("random", 2, "A2.start", "right"),
    ("random", 3, "A3.start", "third"),
    ("random", 5, "A1.start", "left"),
]


@pytest.mark.parametrize(("family", "seed", "event", "agent"), LOSSES, ids=[f"{f}-{s}-{a}" for f, s, _, a in LOSSES])
def test_a_successor_follows_a_loss_claimed_after_the_last_execution(
    monkeypatch: pytest.MonkeyPatch, family: str, seed: int, event: str, agent: str
) -> None:
    """An agent silenced after ``event`` is claimed lost (0.3 s) before the next execution; the grown
    table must drop, as the old one did, every candidate that needs it for unfinished work (on
    8b9c160 it did not: 2 such switches each, and random-2 died at A4.end's deadline)."""
    plan = parse_plan(generate(family, seed))
    comps = sampled_components(decision_diagram(plan), 4)
    needing: list[tuple[float, str]] = []
    enter = GrowingDispatcher._enter

    def spy(self: GrowingDispatcher, succ: Any, old: Any, point: float, switch: float) -> bool:
        ok = enter(self, succ, old, point, switch)
        t = succ.state.table
        for lost in succ.claims.lost if ok else ():
            # the plan's own terms: a candidate whose performer of an unfinished activity is the lost agent
            for k in np.flatnonzero(succ.state.alive).tolist():
                who = t.assignments[int(t.cand_assign[k])]
                if any(who[a.id] == lost and a.end not in succ.state.history() for a in plan.activities):
                    needing.append((switch, lost))
        return ok

    monkeypatch.setattr(GrowingDispatcher, "_enter", spy)
    config = SimConfig(seed=seed, lose=(agent, event), heartbeat=0.1, loss_timeout=0.3, grow=Growth(extra=4, lead=0.5))
    res = simulate(CandidateTable.from_components(comps), config, comps)
    assert res.completed and res.agents_agree, res.reason
    assert check_trace(plan, res.trace) == []
    assert needing == []
    assert sum(g.switches for g in res.growth.values()) > 0


CHUNKS = [("paper", 4), ("milestones", 6), ("three", 1), ("tight", 2), ("concurrent", 8), ("random", 7)]


@pytest.mark.parametrize(("family", "seed"), CHUNKS, ids=[f"{f}-{s}" for f, s in CHUNKS])
def test_what_a_successor_holds_at_its_switch_does_not_depend_on_when_it_was_brought_up(
    monkeypatch: pytest.MonkeyPatch, family: str, seed: int
) -> None:
    """Brought up after every call (by whole instants), or all at once at the switch: the same
    live candidates, witnesses and decisions, so that agents whose jobs ran at other times agree."""
    plan = parse_plan(generate(family, seed))
    comps = sampled_components(decision_diagram(plan), 2)
    table = CandidateTable.from_components(comps)
    config = SimConfig(seed=seed, delay=0.01, jitter=0.02, duplicate=0.1, robot_timing="ends", grow=Growth(extra=3, lead=0.3))
    seen: list[tuple[str, float, list[bool], list[bool]]] = []
    enter = GrowingDispatcher._enter

    def spy(self: GrowingDispatcher, succ: Any, old: Any, point: float, switch: float) -> bool:
        ok = enter(self, succ, old, point, switch)
        if ok:
            seen.append((old.config.agent, switch, succ.state.alive.tolist(), succ.promises._witnesses().tolist()))
        return ok

    monkeypatch.setattr(GrowingDispatcher, "_enter", spy)
    often = simulate(table, config, comps)
    by_call, seen[:] = list(seen), []
    inputs = GrowingDispatcher._sync_inputs

    def at_the_switch_only(self: GrowingDispatcher, due: Any, settled_only: bool = False) -> Any:
        return None if settled_only else inputs(self, due)

    monkeypatch.setattr(GrowingDispatcher, "_sync_inputs", at_the_switch_only)
    once = simulate(table, config, comps)
    assert often.completed and once.completed, (often.reason, once.reason)
    assert by_call and by_call == seen
    assert often.histories == once.histories and often.logs == once.logs
