"""Promises to running robots: once a robot runs with a finish window, every finish time in it can be
completed from, whatever the other agents claim meanwhile (the regressions of issue 9, part 1).

Every run is checked against the plan's own semantics (``check_trace``) and the brute-force oracle;
the plans in ``tests/data/promises`` are the families' plans on which the dispatcher failed before
(``scripts/dispatch_stress.py --failures``), kept as files so a change of generator keeps them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import brute
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.dispatch import CandidateTable, Dispatcher
from chaski_core.sim import ROBOT_TIMINGS, SimConfig, simulate
from chaski_core.trace import check_trace

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data" / "promises"
SHIPPED = {"fig2": ROOT / "plans" / "paper_fig2.yaml", "two-arm": ROOT / "plans" / "barrett_two_arm.yaml"}
#: (label, delay, jitter, duplicate): the stress harness's networks
NETS = {"quiet": (0.0, 0.0, 0.0), "5+5": (0.005, 0.005, 0.0), "10+20+dup": (0.01, 0.02, 0.3)}

_TABLES: dict[str, CandidateTable] = {}


def load(name: str) -> dict[str, Any]:
    path = SHIPPED.get(name, DATA / f"{name}.yaml")
    data: dict[str, Any] = yaml.safe_load(path.read_text())
    return data


def table_of(name: str) -> CandidateTable:
    if name not in _TABLES:
        _TABLES[name] = CandidateTable.from_compiled(ica_map(parse_plan(load(name))))
    return _TABLES[name]


def assert_sound(name: str, config: SimConfig) -> None:
    """The run completes, the agents agree, the trace is valid, and no promise had to be given up."""
    doc = load(name)
    result = simulate(table_of(name), config)
    assert result.completed and result.agents_agree, result.reason
    assert not check_trace(parse_plan(doc), result.trace)
    times = {e: t for e, (t, _) in result.trace.events.items()}
    assert not brute.valid_execution(doc, times, dict(result.trace.assignments))
    for agent, log in result.logs.items():
        assert not [line for line in log if "finish window" in line], (agent, log)


# each failure as filed: (plan, seed, network, robot timing)
FILED = [
    ("fig2", 1, "10+20+dup", "uniform"),
    ("fig2", 2, "10+20+dup", "uniform"),
    ("paper-k3-h1-p0-s1-slack5", 1, "5+5", "high"),
    ("paper-k3-h1-p0-s3-slack1", 1, "5+5", "ends"),
    ("paper-k4-h1-p0-s4-slack1", 1, "10+20+dup", "uniform"),
    ("milestones-m3-a2-s0-slack6", 1, "quiet", "high"),
    ("milestones-m3-a2-s0-slack6", 1, "quiet", "ends"),
    ("milestones-m3-a2-s0-slack6", 1, "5+5", "high"),
    ("milestones-m2-a3-s1-slack16", 1, "5+5", "uniform"),
    ("milestones-m2-a3-s1-slack16", 1, "5+5", "low"),
    ("three-k3-h1-s0-slack12", 1, "5+5", "high"),
    ("three-k3-h1-s0-slack12", 1, "5+5", "ends"),
    ("three-k4-h1-s2-slack1", 1, "quiet", "high"),
    ("three-k3-h0-s8-slack19", 1, "10+20+dup", "uniform"),
    ("three-k3-h0-s8-slack19", 1, "10+20+dup", "low"),
    ("tight-milestones-m2-a3-s1-slack2", 1, "quiet", "high"),
    ("tight-milestones-m2-a3-s1-slack2", 1, "5+5", "high"),
    ("tight-milestones-m2-a3-s1-slack2", 1, "10+20+dup", "uniform"),
    ("tight-paper-k3-h1-p1-s2-slack0", 1, "5+5", "ends"),
    ("tight-milestones-m2-a3-s5-slack1", 1, "quiet", "uniform"),
    ("milestones-m3-a2-s0-slack6", 1, "5+5", "ends"),
    ("two-arm", 1, "5+5", "high"),
    ("paper-k4-h0-p2-s14-slack6", 1, "quiet", "high"),
    ("paper-k2-h1-p0-s32-slack2", 1, "5+5", "low"),
    ("paper-k3-h0-p3-s46-slack1", 2, "quiet", "ends"),
    ("milestones-m3-a2-s5-slack9", 3, "quiet", "uniform"),
    ("milestones-m2-a3-s44-slack20", 1, "quiet", "low"),
    ("three-k4-h1-s2-slack1", 2, "quiet", "ends"),
    ("three-k4-h1-s78-slack4", 1, "quiet", "uniform"),
    ("tight-milestones-m2-a3-s1-slack2", 2, "quiet", "ends"),
    ("tight-paper-k2-h1-p0-s14-slack1", 1, "5+5", "low"),
    ("random-n6-a3-s75", 1, "quiet", "low"),
    ("random-n6-a3-s75", 1, "quiet", "ends"),
    ("random-n6-a3-s75", 1, "5+5", "low"),
    ("random-n6-a3-s75", 1, "5+5", "ends"),
    ("random-n6-a3-s75", 2, "10+20+dup", "uniform"),
    # an end that waits for another agent's start: that start is chosen before the finish is known
    ("milestones-m2-a3-s40-slack9", 1, "quiet", "low"),
    ("milestones-m2-a3-s40-slack9", 1, "quiet", "ends"),
    ("milestones-m2-a3-s40-slack9", 2, "10+20+dup", "uniform"),
    ("milestones-m2-a3-s14-slack18", 1, "10+20+dup", "uniform"),
    ("milestones-m2-a3-s14-slack18", 1, "10+20+dup", "high"),
    # robots at the high end of their windows, two starts due at one instant and no round to spare:
    # each agent takes its part of the first candidate that allows one of the urgent groups
    ("tight-milestones-m2-a2-s47-slack2", 3, "quiet", "high"),
    ("tight-milestones-m2-a2-s47-slack2", 4, "10+20+dup", "ends"),
    ("tight-milestones-m2-a2-s51-slack2", 3, "quiet", "high"),
    ("tight-milestones-m2-a2-s51-slack2", 4, "5+5", "ends"),
    ("milestones-m3-a2-s52-slack6", 3, "quiet", "high"),
    ("milestones-m3-a2-s52-slack6", 4, "10+20+dup", "ends"),
    ("milestones-m3-a2-s64-slack6", 3, "5+5", "high"),
    ("milestones-m3-a2-s64-slack6", 4, "quiet", "ends"),
]


@pytest.mark.parametrize(("name", "seed", "net", "timing"), FILED, ids=[f"{p}-s{s}-{n}-{t}" for p, s, n, t in FILED])
def test_filed_failure_now_completes_validly(name: str, seed: int, net: str, timing: str) -> None:
    delay, jitter, dup = NETS[net]
    assert_sound(name, SimConfig(seed=seed, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing))


@pytest.mark.parametrize("name", sorted(p.stem for p in DATA.glob("*.yaml")))
@pytest.mark.parametrize("timing", ROBOT_TIMINGS)
def test_robots_may_finish_anywhere_in_their_windows(name: str, timing: str) -> None:
    # the same plans under every network and another seed: a promise holds at both ends of a window
    for delay, jitter, dup in NETS.values():
        assert_sound(name, SimConfig(seed=7, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing))


def test_fig2_in_the_paper_style_completes_under_noise_for_many_seeds() -> None:
    for seed in range(1, 13):
        assert_sound("fig2", SimConfig(seed=seed, delay=0.01, jitter=0.02, duplicate=0.3))


def ride_along_doc() -> dict[str, Any]:
    """X (by a) lasts exactly 1 and must end with e <= 1.015; X.start is claimed one D after the epoch,
    so X.end >= 1 + D and, with e riding in X.end's claim, the plan needs D <= 0.015."""
    return {
        "format": "chaski-plan/1",
        "name": "needs-small-settle",
        "agents": ["a", "b"],
        "events": ["e"],
        "activities": [{"id": "X", "options": {"a": [1.0, 1.0]}}, {"id": "Y", "options": {"b": [0.5, 0.5]}}],
        "constraints": [{"from": "s", "to": "e", "max": 1.015}, {"from": "X.end", "to": "e"}, {"from": "Y.end", "to": "e"}],
    }


def test_start_names_the_largest_settle_interval_that_works() -> None:
    table = CandidateTable.from_compiled(ica_map(parse_plan(ride_along_doc())))
    d = Dispatcher(table, "a", settle=0.02)
    out = d.start(-0.05)
    assert d.failure is not None and out.wake_at is None and not out.messages
    assert "D = 0.02" in d.failure
    largest = float(d.failure.rsplit("about ", 1)[1].split()[0])
    assert 0.0149 <= largest <= 0.015 + 1e-6  # the plan's own arithmetic: 1.015 - 1
    result = simulate(table, SimConfig(seed=0, delay=0.0, settle=0.02))
    assert not result.completed and result.reason == d.failure  # said before the epoch, not mid-run
    assert "s" not in result.trace.events
    ok = simulate(table, SimConfig(seed=0, delay=0.0, settle=0.0149))
    assert ok.completed and not check_trace(parse_plan(ride_along_doc()), ok.trace)


def test_every_agent_holds_the_same_promises() -> None:
    # drive the dispatchers of Fig. 2 by hand (no delay); whenever they hold the same history, they
    # must hold the same promises, computed by each from that history alone
    table = table_of("fig2")
    agents = list(table.agents)
    disp = {a: Dispatcher(table, a, settle=0.01) for a in agents}
    inbox: list[tuple[float, str, Any]] = []
    robots: dict[str, tuple[float, str]] = {}
    now = -0.02
    seen_two = False

    def take(agent: str, out: Any, t: float) -> None:
        for m in out.messages:
            inbox.extend((t, peer, m) for peer in agents if peer != agent)
        for c in out.commands:
            if type(c).__name__ == "StartActivity":
                robots[agent] = (c.finish_hi, c.activity)  # the latest finish it was promised
        if out.wake_at is not None:
            inbox.append((out.wake_at, agent, None))

    for a in agents:
        take(a, disp[a].start(now), now)
    for _ in range(5000):
        if all(d.finished for d in disp.values()):
            break
        due = [(t, 0, i) for i, (t, _, _) in enumerate(inbox)] + [(t, 1, a) for a, (t, _) in robots.items()]
        t, kind, key = min(due, key=lambda x: (x[0], x[1], str(x[2])))
        now = max(now, t)
        if kind == 0:
            _, agent, msg = inbox.pop(int(key))
            out = disp[agent].tick(now) if msg is None else disp[agent].on_message(msg, now)
        else:
            agent = str(key)
            _, act = robots.pop(agent)
            out = disp[agent].on_robot_done(act, now)
        take(agent, out, now)
        # the same history so far, each at rest (a call that left work has not made its promises yet)
        rest = all(not d.slices.busy for d in disp.values())
        if rest and all(d.history() == disp[agents[0]].history() for d in disp.values()):
            promised = [d.promises.finish for d in disp.values()]
            assert all(p == promised[0] for p in promised)
            seen_two = seen_two or len(promised[0]) >= 2
    assert all(d.done for d in disp.values()) and seen_two
