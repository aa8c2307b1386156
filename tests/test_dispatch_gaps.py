"""An activity's end that must wait for another agent's claim: the gap in the promise rule (issue 9, part 1).

The shape: a running robot's end x waits for a pending event e of another claim (dist(x, e) <= -D in
the D-tightened network), and e's own room depends on when x comes (dist(e, x) finite). Then e is
fixed before the robot is done, so one time for e must serve every finish in the promised window:
the window may be no wider than dist(e, x) + dist(x, e). Before the fix the promise ignored that and
a robot done anywhere in it could leave e no time at all ("e can no longer be executed in time").

Each plan is inlined (the two ``milestones`` plans as ``chaski_core.families`` generated them, seeds
14 and 40, on which ``scripts/dispatch_stress.py --only milestones --plans 45 --sim-seeds 2`` failed);
every run must complete with the agents agreeing and a trace valid by the plan's own semantics.
A second shape, found by a wider stress run (``RACES``): two agents each claim, for the last
instant, the start the other one needed; the claim resolved first must not leave only candidates
whose urgent start no claim of that instant holds (the package settles it by having every agent
take its part of the first witness, ``policy``). A third
(``NOW_OR_NEVER``): a start granted at an instant must leave a later claim of that instant room
when that claim is the last chance of its event (``_leave_the_queued``).

These cases were found and fixed once by an independent attempt on the single-module dispatcher;
they stand here as regressions the package must pass.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.dispatch import CandidateTable, Dispatcher
from chaski_core.plan import load_plan
from chaski_core.protocol import Claim
from chaski_core.sim import ROBOT_TIMINGS, SimConfig, simulate
from chaski_core.trace import check_trace

ROOT = Path(__file__).resolve().parent.parent
NETS = {"quiet": (0.0, 0.0, 0.0), "5+5": (0.005, 0.005, 0.0), "10+20+dup": (0.01, 0.02, 0.3)}


def _completes_validly(doc: dict[str, Any], seed: int, net: str, timing: str) -> None:
    """The plan ``doc``, simulated under network ``net`` with robots finishing by ``timing``,
    completes with every agent holding the same history, and its trace satisfies the plan."""
    delay, jitter, dup = NETS[net]
    result = simulate(
        CandidateTable.from_compiled(ica_map(parse_plan(doc))),
        SimConfig(seed=seed, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing),
    )
    assert result.completed and result.agents_agree, result.reason
    assert not check_trace(parse_plan(doc), result.trace)


def _phases(name: str, deadline: float, opts: list[dict[str, list[float]]], gaps: list[tuple[float, float]]) -> dict[str, Any]:
    """The families' ``milestones`` shape: two phases of three activities, m1 and m2 between them, gaps
    (min, max) between consecutive starts of a phase, and a deadline on m2."""
    acts = [f"P{p}_{i}" for p in (1, 2) for i in (1, 2, 3)]
    cons: list[dict[str, Any]] = [{"from": "s", "to": "m2", "min": 0, "max": deadline}]
    for p, m in ((1, "m1"), (2, "m2")):
        for i in (1, 2, 3):
            if p == 2:
                cons.append({"from": "m1", "to": f"P2_{i}.start", "min": 0.0, "max": None})
            cons.append({"from": f"P{p}_{i}.end", "to": m, "min": 0.0, "max": None})
        for i, (lo, hi) in zip((1, 2), gaps[2 * (p - 1) : 2 * p], strict=True):
            cons.append({"from": f"P{p}_{i}.start", "to": f"P{p}_{i + 1}.start", "min": lo, "max": hi})
    cons.append({"from": "m1", "to": "m2", "min": 0, "max": None})
    return {
        "format": "chaski-plan/1",
        "name": name,
        "agents": ["left", "right"],
        "epoch": "s",
        "events": ["m1", "m2"],
        "activities": [{"id": a, "options": o} for a, o in zip(acts, opts, strict=True)],
        "constraints": cons,
    }


PLANS: dict[str, dict[str, Any]] = {
    # right starts P2_3 ([2, 4]); P2_2.start <= P2_3.start + 2 must precede P2_3.end, and left's P2_2
    # must start within 1 of right's P2_1, which follows P2_3: P2_2.start in [f + 2D - 1, f]
    "milestones-m2-a3-s40-slack9": _phases(
        "milestones-m2-a3-s40-slack9",
        15.0,
        [
            {"left": [3.0, 6.0], "right": [2.0, 3.0]},
            {"left": [4.0, 5.0], "right": [3.0, 4.0]},
            {"left": [3.0, 6.0], "right": [4.0, 7.0]},
            {"left": [5.0, 6.0], "right": [5.0, 8.0]},
            {"left": [6.0, 8.0], "right": [9.0, 10.0]},
            {"left": [3.0, 6.0], "right": [2.0, 4.0]},
        ],
        [(-3.0, 2.0), (-1.0, 4.0), (-1.0, 1.0), (-2.0, 3.0)],
    ),
    # left starts P1_3 ([2, 5]) first; right's P1_2.start <= P1_3.start + 2 precedes P1_3.end, and it
    # must start within 2 of left's P1_1, which follows P1_3
    "milestones-m2-a3-s14-slack18": _phases(
        "milestones-m2-a3-s14-slack18",
        15.0625,
        [
            {"left": [4.0, 6.0], "right": [4.0, 7.0]},
            {"left": [2.0, 3.0], "right": [4.0, 7.0]},
            {"left": [2.0, 5.0], "right": [3.0, 5.0]},
            {"left": [2.0, 5.0], "right": [2.0, 5.0]},
            {"left": [8.0, 9.0], "right": [6.0, 9.0]},
            {"left": [3.0, 4.0]},
        ],
        [(-2.0, 3.0), (-2.0, 2.0), (-1.0, 4.0), (-3.0, 2.0)],
    ),
    # the shape alone: a does X ([1, 2]) then Z; b's Y.start <= X.start + 1 precedes X.end, and
    # Z.start <= Y.start + 1 with Y.end after Z.start: X.end <= Y.start + 1 - 2D, so X's window is
    # at most 1 - 3D wide (one candidate, every seed and timing failed before)
    "precede-micro": {
        "format": "chaski-plan/1",
        "name": "precede-micro",
        "agents": ["a", "b"],
        "epoch": "s",
        "events": ["m"],
        "activities": [
            {"id": "X", "options": {"a": [1.0, 2.0]}},
            {"id": "Z", "options": {"a": [1.0, 1.0]}},
            {"id": "Y", "options": {"b": [1.0, 1.0]}},
        ],
        "constraints": [
            {"from": "X.start", "to": "Y.start", "min": -10, "max": 1.0},
            {"from": "Z.start", "to": "Y.start", "min": -1.0, "max": 10},
            {"from": "X.end", "to": "Z.start", "min": 0.0},
            {"from": "Y.end", "to": "m", "min": 0.0},
            {"from": "Z.end", "to": "m", "min": 0.0},
            {"from": "s", "to": "m", "max": 10},
        ],
    },
}

#: Two agents each claim the start the other needs at the last instant (robots done at the high
#: end): the claim granted first left only candidates whose other urgent start nobody claimed.
#: (``tight`` seeds 47 and 51, ``milestones`` seed 52, found by ``--first-plan 45 --plans 60
#: --first-sim-seed 3 --sim-seeds 1 --only milestones --only tight``.)
RACES: dict[str, dict[str, Any]] = {
    "tight-milestones-m2-a2-s47-slack2": {
        "format": "chaski-plan/1",
        "name": "tight-milestones-m2-a2-s47-slack2",
        "agents": ["left", "right"],
        "epoch": "s",
        "events": ["m1", "m2"],
        "activities": [
            {"id": "P1_1", "options": {"left": [6.0, 7.0], "right": [3.0, 6.0]}},
            {"id": "P1_2", "options": {"left": [3.0, 4.0]}},
            {"id": "P2_1", "options": {"left": [4.0, 7.0], "right": [6.0, 9.0]}},
            {"id": "P2_2", "options": {"left": [5.0, 8.0], "right": [6.0, 8.0]}},
        ],
        "constraints": [
            {"from": "s", "to": "m2", "min": 0, "max": 9.4375},
            {"from": "P1_1.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_2.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_1.start", "to": "P1_2.start", "min": -2.0, "max": 1.0},
            {"from": "m1", "to": "P2_1.start", "min": 0.0, "max": None},
            {"from": "P2_1.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "m1", "to": "P2_2.start", "min": 0.0, "max": None},
            {"from": "P2_2.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "P2_1.start", "to": "P2_2.start", "min": -3.0, "max": 3.0},
            {"from": "m1", "to": "m2", "min": 0, "max": None},
        ],
    },
    "tight-milestones-m2-a2-s51-slack2": {
        "format": "chaski-plan/1",
        "name": "tight-milestones-m2-a2-s51-slack2",
        "agents": ["left", "right"],
        "epoch": "s",
        "events": ["m1", "m2"],
        "activities": [
            {"id": "P1_1", "options": {"left": [8.0, 10.0], "right": [6.0, 8.0]}},
            {"id": "P1_2", "options": {"left": [6.0, 7.0], "right": [9.0, 12.0]}},
            {"id": "P2_1", "options": {"left": [3.0, 5.0], "right": [3.0, 6.0]}},
            {"id": "P2_2", "options": {"left": [2.0, 3.0], "right": [3.0, 5.0]}},
        ],
        "constraints": [
            {"from": "s", "to": "m2", "min": 0, "max": 9.4375},
            {"from": "P1_1.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_2.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_1.start", "to": "P1_2.start", "min": -3.0, "max": 2.0},
            {"from": "m1", "to": "P2_1.start", "min": 0.0, "max": None},
            {"from": "P2_1.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "m1", "to": "P2_2.start", "min": 0.0, "max": None},
            {"from": "P2_2.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "P2_1.start", "to": "P2_2.start", "min": -2.0, "max": 3.0},
            {"from": "m1", "to": "m2", "min": 0, "max": None},
        ],
    },
    "milestones-m3-a2-s52-slack6": {
        "format": "chaski-plan/1",
        "name": "milestones-m3-a2-s52-slack6",
        "agents": ["left", "right"],
        "epoch": "s",
        "events": ["m1", "m2", "m3"],
        "activities": [
            {"id": "P1_1", "options": {"left": [3.0, 6.0], "right": [4.0, 6.0]}},
            {"id": "P1_2", "options": {"right": [6.0, 9.0]}},
            {"id": "P2_1", "options": {"left": [6.0, 7.0], "right": [8.0, 11.0]}},
            {"id": "P2_2", "options": {"left": [6.0, 9.0], "right": [8.0, 9.0]}},
            {"id": "P3_1", "options": {"left": [2.0, 4.0], "right": [2.0, 4.0]}},
            {"id": "P3_2", "options": {"left": [6.0, 9.0], "right": [4.0, 5.0]}},
        ],
        "constraints": [
            {"from": "s", "to": "m3", "min": 0, "max": 19.875},
            {"from": "P1_1.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_2.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_1.start", "to": "P1_2.start", "min": -3.0, "max": 2.0},
            {"from": "m1", "to": "P2_1.start", "min": 0.0, "max": None},
            {"from": "P2_1.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "m1", "to": "P2_2.start", "min": 0.0, "max": None},
            {"from": "P2_2.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "P2_1.start", "to": "P2_2.start", "min": -2.0, "max": 2.0},
            {"from": "m1", "to": "m2", "min": 0, "max": None},
            {"from": "m2", "to": "P3_1.start", "min": 0.0, "max": None},
            {"from": "P3_1.end", "to": "m3", "min": 0.0, "max": None},
            {"from": "m2", "to": "P3_2.start", "min": 0.0, "max": None},
            {"from": "P3_2.end", "to": "m3", "min": 0.0, "max": None},
            {"from": "P3_1.start", "to": "P3_2.start", "min": -2.0, "max": 3.0},
            {"from": "m2", "to": "m3", "min": 0, "max": None},
        ],
    },
}
PLANS.update(RACES)

#: A start granted at an instant whose later claim holds an event that must come by then or never
#: (it can come no later than within D, and before the new end): the new promise leaves that claim
#: room (``tight`` seeds 63 and 87, found by the same run).
NOW_OR_NEVER: dict[str, dict[str, Any]] = {
    "tight-milestones-m2-a3-s63-slack0": {
        "format": "chaski-plan/1",
        "name": "tight-milestones-m2-a3-s63-slack0",
        "agents": ["left", "right"],
        "epoch": "s",
        "events": ["m1", "m2"],
        "activities": [
            {"id": "P1_1", "options": {"left": [6.0, 9.0], "right": [4.0, 5.0]}},
            {"id": "P1_2", "options": {"left": [5.0, 6.0], "right": [4.0, 7.0]}},
            {"id": "P1_3", "options": {"left": [8.0, 9.0], "right": [6.0, 8.0]}},
            {"id": "P2_1", "options": {"left": [4.0, 5.0], "right": [3.0, 5.0]}},
            {"id": "P2_2", "options": {"left": [8.0, 9.0], "right": [6.0, 8.0]}},
            {"id": "P2_3", "options": {"left": [4.0, 5.0], "right": [2.0, 5.0]}},
        ],
        "constraints": [
            {"from": "s", "to": "m2", "min": 0, "max": 18.375},
            {"from": "P1_1.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_2.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_3.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_1.start", "to": "P1_2.start", "min": -1.0, "max": 4.0},
            {"from": "P1_2.start", "to": "P1_3.start", "min": -2.0, "max": 2.0},
            {"from": "m1", "to": "P2_1.start", "min": 0.0, "max": None},
            {"from": "P2_1.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "m1", "to": "P2_2.start", "min": 0.0, "max": None},
            {"from": "P2_2.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "m1", "to": "P2_3.start", "min": 0.0, "max": None},
            {"from": "P2_3.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "P2_1.start", "to": "P2_2.start", "min": -3.0, "max": 3.0},
            {"from": "P2_2.start", "to": "P2_3.start", "min": -2.0, "max": 1.0},
            {"from": "m1", "to": "m2", "min": 0, "max": None},
        ],
    },
    "tight-milestones-m2-a3-s87-slack1": {
        "format": "chaski-plan/1",
        "name": "tight-milestones-m2-a3-s87-slack1",
        "agents": ["left", "right"],
        "epoch": "s",
        "events": ["m1", "m2"],
        "activities": [
            {"id": "P1_1", "options": {"left": [3.0, 6.0], "right": [6.0, 9.0]}},
            {"id": "P1_2", "options": {"left": [3.0, 4.0], "right": [5.0, 8.0]}},
            {"id": "P1_3", "options": {"left": [3.0, 5.0], "right": [4.0, 7.0]}},
            {"id": "P2_1", "options": {"left": [5.0, 7.0]}},
            {"id": "P2_2", "options": {"left": [6.0, 7.0], "right": [9.0, 12.0]}},
            {"id": "P2_3", "options": {"left": [2.0, 3.0], "right": [2.0, 4.0]}},
        ],
        "constraints": [
            {"from": "s", "to": "m2", "min": 0, "max": 15.5},
            {"from": "P1_1.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_2.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_3.end", "to": "m1", "min": 0.0, "max": None},
            {"from": "P1_1.start", "to": "P1_2.start", "min": -2.0, "max": 4.0},
            {"from": "P1_2.start", "to": "P1_3.start", "min": -3.0, "max": 3.0},
            {"from": "m1", "to": "P2_1.start", "min": 0.0, "max": None},
            {"from": "P2_1.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "m1", "to": "P2_2.start", "min": 0.0, "max": None},
            {"from": "P2_2.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "m1", "to": "P2_3.start", "min": 0.0, "max": None},
            {"from": "P2_3.end", "to": "m2", "min": 0.0, "max": None},
            {"from": "P2_1.start", "to": "P2_2.start", "min": -3.0, "max": 2.0},
            {"from": "P2_2.start", "to": "P2_3.start", "min": -1.0, "max": 3.0},
            {"from": "m1", "to": "m2", "min": 0, "max": None},
        ],
    },
}
PLANS.update(NOW_OR_NEVER)

_TABLES: dict[str, CandidateTable] = {}


def table_of(name: str) -> CandidateTable:
    if name not in _TABLES:
        _TABLES[name] = CandidateTable.from_compiled(ica_map(parse_plan(PLANS[name])))
    return _TABLES[name]


def assert_sound(name: str, config: SimConfig) -> None:
    result = simulate(table_of(name), config)
    assert result.completed and result.agents_agree, result.reason
    assert not check_trace(parse_plan(PLANS[name]), result.trace)
    assert set(result.trace.events) == set(parse_plan(PLANS[name]).events)
    for agent, log in result.logs.items():
        assert not [line for line in log if "finish window" in line], (agent, log)


# each failure of the stress run: (plan, seed, network, robot timing)
FAILED = [
    ("milestones-m2-a3-s14-slack18", 1, "10+20+dup", "uniform"),
    ("milestones-m2-a3-s14-slack18", 1, "10+20+dup", "high"),
    ("milestones-m2-a3-s14-slack18", 2, "10+20+dup", "uniform"),
    ("milestones-m2-a3-s14-slack18", 2, "10+20+dup", "high"),
    ("milestones-m2-a3-s40-slack9", 1, "quiet", "low"),
    ("milestones-m2-a3-s40-slack9", 1, "quiet", "ends"),
    ("milestones-m2-a3-s40-slack9", 1, "5+5", "low"),
    ("milestones-m2-a3-s40-slack9", 1, "5+5", "ends"),
    ("milestones-m2-a3-s40-slack9", 1, "10+20+dup", "uniform"),
    ("milestones-m2-a3-s40-slack9", 1, "10+20+dup", "low"),
    ("milestones-m2-a3-s40-slack9", 1, "10+20+dup", "ends"),
    ("milestones-m2-a3-s40-slack9", 2, "quiet", "low"),
    ("milestones-m2-a3-s40-slack9", 2, "5+5", "low"),
    ("milestones-m2-a3-s40-slack9", 2, "10+20+dup", "low"),
]


@pytest.mark.parametrize(("name", "seed", "net", "timing"), FAILED, ids=[f"{p}-s{s}-{n}-{t}" for p, s, n, t in FAILED])
def test_stress_failure_now_completes_validly(name: str, seed: int, net: str, timing: str) -> None:
    delay, jitter, dup = NETS[net]
    assert_sound(name, SimConfig(seed=seed, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing))


@pytest.mark.parametrize("timing", ROBOT_TIMINGS)
@pytest.mark.parametrize("net", sorted(NETS))
def test_the_shape_alone_completes_at_both_ends_of_the_window(net: str, timing: str) -> None:
    delay, jitter, dup = NETS[net]
    for seed in (1, 5):
        assert_sound("precede-micro", SimConfig(seed=seed, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing))


RACED = [
    ("tight-milestones-m2-a2-s47-slack2", "quiet", "high"),
    ("tight-milestones-m2-a2-s47-slack2", "5+5", "ends"),
    ("tight-milestones-m2-a2-s47-slack2", "10+20+dup", "high"),
    ("tight-milestones-m2-a2-s51-slack2", "quiet", "ends"),
    ("tight-milestones-m2-a2-s51-slack2", "5+5", "high"),
    ("tight-milestones-m2-a2-s51-slack2", "10+20+dup", "ends"),
    ("milestones-m3-a2-s52-slack6", "quiet", "high"),
    ("milestones-m3-a2-s52-slack6", "5+5", "high"),
    ("milestones-m3-a2-s52-slack6", "10+20+dup", "high"),
]


@pytest.mark.parametrize(("name", "net", "timing"), RACED, ids=[f"{p}-{n}-{t}" for p, n, t in RACED])
def test_a_race_for_the_last_instant_is_resolved_for_a_live_candidate(name: str, net: str, timing: str) -> None:
    delay, jitter, dup = NETS[net]
    assert_sound(name, SimConfig(seed=3, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing))


@pytest.mark.parametrize(
    ("name", "net"),
    [
        ("tight-milestones-m2-a3-s63-slack0", "5+5"),
        ("tight-milestones-m2-a3-s63-slack0", "10+20+dup"),
        ("tight-milestones-m2-a3-s87-slack1", "10+20+dup"),
    ],
)
def test_a_claim_of_the_same_instant_keeps_its_only_chance(name: str, net: str) -> None:
    delay, jitter, dup = NETS[net]
    assert_sound(name, SimConfig(seed=3, delay=delay, jitter=jitter, duplicate=dup))


def test_the_window_is_no_wider_than_the_preceding_claim_leaves() -> None:
    # the plan's own arithmetic: X.end <= Y.start + 1 - 2D and Y.start <= X.end - D, so X.end's
    # claims spread over at most 1 - 3D; the end is claimed D after the robot is done
    d = 0.01
    result = simulate(table_of("precede-micro"), SimConfig(seed=1, delay=0.0, settle=d, robot_timing="high"))
    assert result.completed, result.reason
    times = {e: t for e, (t, _) in result.trace.events.items()}
    assert times["Y.start"] <= times["X.end"] - d + 1e-6
    assert times["X.end"] <= times["Y.start"] + 1 - 2 * d + 1e-6


#: A milestone the candidate forces to one instant with an activity's end comes in that end's
#: claim, not in the claim of the other ends it waits for: that wait costs D like any other
#: (``three`` seed 101: e = RB1.end = 11 when left does RB1 in [11, 12] before e <= 11).
GROUPED_MILESTONE: dict[str, Any] = {
    "format": "chaski-plan/1",
    "name": "three-k3-h0-s101-slack17",
    "agents": ["left", "right", "third"],
    "epoch": "s",
    "events": ["e"],
    "activities": [
        {"id": "RB1", "options": {"left": [11.0, 12.0], "third": [9.0, 10.0]}},
        {"id": "RB2", "options": {"left": [9.0, 10.0], "right": [9.0, 11.0], "third": [6.0, 9.0]}},
        {"id": "RB3", "options": {"right": [8.0, 11.0], "third": [6.0, 8.0]}},
    ],
    "constraints": [
        {"from": "s", "to": "e", "min": 0, "max": 11.0},
        *({"from": f"RB{i}.end", "to": "e", "min": 0.0, "max": None} for i in (1, 2, 3)),
    ],
}

#: Two starts that must both be claimed at one instant, each doable by either agent: the agent
#: with one urgent option and the agent with two must take their parts of one schedule (the first
#: witness), or both claim the same start and the other is lost (``tight`` seed 97).
ONE_SCHEDULE: dict[str, Any] = {
    "format": "chaski-plan/1",
    "name": "tight-milestones-m2-a2-s97-slack2",
    "agents": ["left", "right"],
    "epoch": "s",
    "events": ["m1", "m2"],
    "activities": [
        {"id": "P1_1", "options": {"left": [6.0, 8.0]}},
        {"id": "P1_2", "options": {"left": [3.0, 5.0], "right": [2.0, 4.0]}},
        {"id": "P2_1", "options": {"left": [1.0, 4.0], "right": [2.0, 5.0]}},
        {"id": "P2_2", "options": {"left": [2.0, 5.0], "right": [2.0, 5.0]}},
    ],
    "constraints": [
        {"from": "s", "to": "m2", "min": 0, "max": 8.5625},
        {"from": "P1_1.end", "to": "m1", "min": 0.0, "max": None},
        {"from": "P1_2.end", "to": "m1", "min": 0.0, "max": None},
        {"from": "P1_1.start", "to": "P1_2.start", "min": -2.0, "max": 2.0},
        {"from": "m1", "to": "P2_1.start", "min": 0.0, "max": None},
        {"from": "P2_1.end", "to": "m2", "min": 0.0, "max": None},
        {"from": "m1", "to": "P2_2.start", "min": 0.0, "max": None},
        {"from": "P2_2.end", "to": "m2", "min": 0.0, "max": None},
        {"from": "P2_1.start", "to": "P2_2.start", "min": -3.0, "max": 4.0},
        {"from": "m1", "to": "m2", "min": 0, "max": None},
    ],
}
PLANS[GROUPED_MILESTONE["name"]] = GROUPED_MILESTONE
PLANS[ONE_SCHEDULE["name"]] = ONE_SCHEDULE

#: each failure of the second stress batch at 5f85b25 (both plans failed under every network with
#: robots at the top or the ends of their windows)
LATE_ROBOTS = [
    (name, seed, net, timing)
    for name, seed in ((GROUPED_MILESTONE["name"], 3), (GROUPED_MILESTONE["name"], 4), (ONE_SCHEDULE["name"], 5))
    for net in NETS
    for timing in ("high", "ends")
]


@pytest.mark.parametrize(("name", "seed", "net", "timing"), LATE_ROBOTS, ids=[f"{p}-s{s}-{n}-{t}" for p, s, n, t in LATE_ROBOTS])
def test_robots_late_in_their_windows_meet_a_grouped_milestone_and_one_schedule(
    name: str, seed: int, net: str, timing: str
) -> None:
    delay, jitter, dup = NETS[net]
    assert_sound(name, SimConfig(seed=seed, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing))


def test_a_milestone_grouped_with_an_end_waits_a_settle_interval_for_the_other_ends() -> None:
    # the plan's own arithmetic: e = RB1.end = 11 if left does RB1 (it needs 11 from the epoch), and
    # e waits for RB2.end in a claim of its own group, so RB2's robot is done by 11 - 2D
    d = 0.01
    result = simulate(table_of(GROUPED_MILESTONE["name"]), SimConfig(seed=3, delay=0.0, settle=d, robot_timing="high"))
    assert result.completed, result.reason
    times = {e: (t, who) for e, (t, who) in result.trace.events.items()}
    if times["RB1.end"][1] == "left":
        assert times["RB2.end"][0] <= times["e"][0] - d + 1e-6


def _fig2_pair(settle: float) -> tuple[Dispatcher, Dispatcher]:
    table = CandidateTable.from_compiled(ica_map(load_plan(ROOT / "plans" / "paper_fig2.yaml")))
    return tuple(  # type: ignore[return-value]
        Dispatcher(table, name, settle=settle, heartbeat=0.5, loss_timeout=2.0) for name in ("left", "right")
    )


def test_an_epoch_nobody_claimed_in_time_fails_the_run_at_once() -> None:
    """Found over DDS at rate 4 (a first wake-up late by more than D): the run waited forever.

    The trace semantics put the epoch at 0 and a claim settles D after it is made, so a team whose
    agents all began after -D can never execute it: the run must fail at 0, naming the epoch.
    """
    left, right = _fig2_pair(0.5)
    for d in (left, right):
        out = d.start(-0.2)  # past -D = -0.5: no claim made now can settle by 0
        assert not any(isinstance(m, Claim) for m in out.messages)
        assert not d.finished and out.wake_at is not None and out.wake_at <= 1e-5  # woken at 0 to find it lost
    left.tick(0.05)
    assert left.finished and left.failure is not None
    assert "epoch s" in left.failure and "-0.5" in left.failure


def test_the_epoch_is_claimed_at_start_so_late_wake_ups_after_it_lose_nothing() -> None:
    """Seen over DDS under load (2026-12-20): every agent's wake-up for -D came 0.2-0.3 s late, its
    claim then settled after 0, and the run failed. The epoch's time is 0 whatever happens before
    it, so each agent claims it in its first call; the next call may come late, even after 0."""
    left, right = _fig2_pair(0.5)
    sent = {d.config.agent: [m for m in d.start(-2.0).messages if isinstance(m, Claim)] for d in (left, right)}
    for claims in sent.values():
        assert [(c.events, c.time) for c in claims] == [(("s",), 0.0)]
    for m in sent["left"]:
        right.on_message(m, -1.9)
    for m in sent["right"]:
        left.on_message(m, -1.9)
    for d in (left, right):
        d.tick(0.3)  # the first wake-up after start, 0.8 s late for -D and 0.3 s late for 0
    for d in (left, right):
        assert d.failure is None and d.state.executed[d.state.table.epoch]
    assert left.history() == right.history()
    assert left.history()["s"][0] == 0.0


@pytest.mark.parametrize("timing", ["uniform", "high"])
def test_a_promise_is_not_built_on_a_schedule_whose_next_claim_is_already_too_late(timing: str) -> None:
    """Found by the stress run of 2026-12-20 (paper family, seed 178; 2.5 ms of slack). At 0.02 right
    starts RB1 and is promised [13, 14], the window of the one schedule in which left does the other
    three activities back to back; but that schedule needs left's first start by 0.0225, which no
    claim made after 0.02 can reach (D = 20 ms). It died at once, and the promise with it: RB1's end
    was due by 13.0625 in every schedule left, after its robot had been allowed to finish at 14."""
    # ``chaski_core.families.generate("paper", 178)`` as it was then, kept here against later changes
    opts = {"RB1": ([9, 12], [13, 14]), "RB2": ([6, 7], [9, 11]), "RB3": ([7, 9], [9, 10]), "RB4": ([9, 11], [12, 15])}
    doc = {
        "format": "chaski-plan/1",
        "name": "paper-k4-h0-p0-s178-slack18",
        "agents": ["left", "right"],
        "epoch": "s",
        "events": ["e"],
        "activities": [{"id": a, "options": {"left": lo, "right": hi}} for a, (lo, hi) in opts.items()],
        "constraints": [{"from": "s", "to": "e", "min": 0, "max": 22.0625}]
        + [{"from": f"{a}.end", "to": "e", "min": 0.0, "max": None} for a in opts],
    }
    _completes_validly(doc, 9, "5+5", timing)


@pytest.mark.parametrize("net", list(NETS))
@pytest.mark.parametrize("timing", ["uniform", "high"])
def test_a_promise_does_not_count_on_an_event_at_an_instant_no_claim_holds(net: str, timing: str) -> None:
    """Found by the stress run of 2026-12-24 (random family, seed 432; every network, every robot
    timing). At 0.01 both agents claim A1's start; right's is granted and its robot is promised a
    finish in [2.51, 6.5]. A finish at 2.51 needs A2 started by left at 0.01 (A2 takes 8.5, then
    A3 within 6 of A1's end), and no claim held A2's start at 0.01: left's claim of that instant
    was for A1. The promise counted A2's start from its D-aware earliest time, 0.01, instead of
    from the soonest a claim can give it, 0.02: left's only room for A2 was gone at once, and the
    run failed at 3.01 ("A2.start can no longer be executed in time")."""
    # ``chaski_core.families.generate("random", 432)`` as it is now, kept here against later changes
    doc = {
        "format": "chaski-plan/1",
        "name": "random-n3-a2-s432",
        "agents": ["left", "right"],
        "epoch": "s",
        "events": ["e"],
        "activities": [
            {"id": "A1", "options": {"left": [8.0, 10.0], "right": [1.5, 6.5]}},
            {"id": "A2", "options": {"left": [8.5, 10.0], "right": [3.0, 8.0]}},
            {"id": "A3", "options": {"left": [5.5, 7.5], "right": [4.0, 5.0]}},
        ],
        "constraints": [
            {"from": "A2.start", "to": "A1.start", "min": -3.0, "max": 7.5},
            {"from": "A2.end", "to": "A3.start", "min": 0.0, "max": 5.5},
            {"from": "A1.end", "to": "A3.start", "min": 0.0, "max": 6.0},
            {"from": "s", "to": "e", "min": 0, "max": 21.5},
        ]
        + [{"from": f"{a}.end", "to": "e"} for a in ("A1", "A2", "A3")],
    }
    _completes_validly(doc, 17, net, timing)


STRESS_1224 = {d["name"]: d for d in yaml.safe_load_all((Path(__file__).parent / "data" / "stress_2026_12_24.yaml").read_text())}
#: where the stress runs of 2026-12-24 met each plan: the simulator's seed and the robot timings
STRESS_1224_RUNS = {
    "tight-milestones-m2-a3-s649-slack2": (25, ("high",)),
    "tight-milestones-m2-a3-s647-slack0": (25, ("high",)),
    "milestones-m3-a2-s609-slack12": (25, ("high",)),
    "tight-milestones-m2-a3-s617-slack2": (25, ("high",)),
    "milestones-m2-a3-s805-slack18": (33, ("uniform", "low")),
    "tight-milestones-m2-a3-s739-slack1": (29, ("high", "ends")),
}


@pytest.mark.parametrize("net", list(NETS))
@pytest.mark.parametrize(
    ("name", "timing"),
    [(name, timing) for name, (_, timings) in STRESS_1224_RUNS.items() for timing in timings],
)
def test_the_plans_of_the_stress_of_2026_12_24(name: str, timing: str, net: str) -> None:
    """Found by the stress runs of 2026-12-24. s649 (plans 600-683, robots at the high end, every
    network): at m1 two schedules are left with no slack, right doing P2_2 then P2_1 or P2_1 then
    P2_2, the first D after m1. Right's two options were judged not urgent (each weighed over every
    candidate giving right the activity, and in the other schedule that start is 2 s later): right
    claimed P2_1's start, left claimed P2_3's at the same time, which only the other schedule
    allows, and was granted first; that schedule needed P2_2's start then, claimed by nobody. s739
    (plans 700-783) failed the same way. Now an option is urgent by the candidates that allow it at
    its time, and a round that is some live candidate's last keeps to the first witness. Urgency
    alone broke s647 (left's claim, not urgent, fitted the other schedule); keeping strictly to the
    first witness broke s609 and s617 (a promise made that round had its witnesses only in the
    other schedules), hence the urgent options kept where the first witness needs nothing of that
    agent. s805 (plans 800-883, robots uniform and low), which the dispatcher without the rule
    completed, failed with it: right, done with P2_2, had two options for the instant, P2_2's end
    alone and with P2_3's start, which the first witness forced to that instant; the end alone was
    counted as fitting it (the support ignored the group), and claimed. Now an option's support is
    what the grant rule finds (``batch_mask``), groups included."""
    doc = STRESS_1224[name]
    seed, _ = STRESS_1224_RUNS[name]
    _completes_validly(doc, seed, net, timing)


def test_an_agent_restarted_before_the_epoch_hears_every_epoch_claim() -> None:
    """Epoch claims are made in ``start``, long before 0, and peers do not keep them for a late
    joiner. An agent restarted between its team's start and -D would resolve only its own: each
    side would have executed the epoch by another agent (found in review). Each agent sends its
    epoch claim again at -D, so every agent up by then resolves the same claims."""
    left, right = _fig2_pair(0.5)
    for m in left.start(-3.0).messages:
        right.on_message(m, -2.9)
    for m in right.start(-3.0).messages:
        left.on_message(m, -2.9)
    right = Dispatcher(right.state.table, "right", settle=0.5, heartbeat=0.5, loss_timeout=2.0)  # restarted
    for m in right.start(-2.0).messages:
        left.on_message(m, -1.9)
    at_d = {d.config.agent: d.tick(-0.5).messages for d in (left, right)}
    assert [(c.events, c.time) for c in at_d["left"] if isinstance(c, Claim)] == [(("s",), 0.0)]
    for m in at_d["left"]:
        right.on_message(m, -0.45)
    for m in at_d["right"]:
        left.on_message(m, -0.45)
    for d in (left, right):
        d.tick(0.0)
    assert left.history() == right.history() and set(left.history()) == {"s"}


STRESS_1225 = {d["name"]: d for d in yaml.safe_load_all((Path(__file__).parent / "data" / "stress_2026_12_25.yaml").read_text())}
#: where the stress runs of 2026-12-25 met each plan: the simulator's seed and the robot timings
STRESS_1225_RUNS = {
    "tight-milestones-m2-a3-s1039-slack0": (41, ("high", "ends")),
    "milestones-m2-a3-s1161-slack2": (45, ("uniform",)),
    "random-n5-a2-s1530": (61, ("uniform", "low", "high", "ends")),
    "concurrent-p2-a2-s1931-slack2": (77, ("uniform", "low", "high", "ends")),
    "milestones-m3-a2-s2049-slack9": (81, ("uniform", "low", "high", "ends")),
    "tight-milestones-m2-a3-s2539-slack2": (101, ("uniform", "low", "high", "ends")),
    **{
        name: (1, ("uniform", "low", "high", "ends"))
        for name in (
            "concurrent-p2-a2-s1-slack12",
            "concurrent-p2-a2-s24-slack15",
            "concurrent-p2-a2-s29-slack12",
            "concurrent-p1-a3-s39-slack20",
        )
    },
}


@pytest.mark.parametrize("net", list(NETS))
@pytest.mark.parametrize(
    ("name", "timing"), [(name, timing) for name, (_, timings) in STRESS_1225_RUNS.items() for timing in timings]
)
def test_the_plans_of_the_stress_of_2026_12_25(name: str, timing: str, net: str) -> None:
    """Found by the stress runs of 2026-12-25 (s1039 with 5 ms or more of delay, robots at the high
    end or at either end; s1161 with 10 ms + 20 ms jitter + duplicates, robots uniform). In a round
    that is some schedule's last, an agent kept an urgent option the first witness does not allow
    (allowed where that witness needs nothing of the agent now); but the witness needed the same
    event of it a round later, and the claim, pending until it was settled, kept the agent from
    claiming it again in time: s1039's left claimed P2_2's start for the other schedule's time, the
    first witness alone was left, and its time for P2_2 came while left's claim waited, to be
    rejected. Such an option is now dropped (``ClaimChoice._holds_back``).

    s1530 failed in every network and robot timing: left started A1 (5.5-10 s) at D, and right had
    to start A2 (7-9.5 s) while A1 ran, the two ends within 2 s of each other. A1's robot was
    promised all of [5.5, 10], which no single end of A2 suits, so no window was left for A2's robot
    and A2's start was never granted. A start that must come before a promised end now narrows the
    promise for its activity's end too (``RobotPromises._before_the_end``).

    The ``concurrent`` family, drawn to have that shape, then failed 30 of its first 480 runs on
    s1, s29 and s39 (and s24 once s39 was mended). s39: C1a's start could come at most 2 s after
    C1b's, done; only its window, not a path over the pending events, put it before C1b's end, so
    it was not counted as coming before. s29: C1a and C1b started in one claim; C1a's promise, made
    first, did not count C1b's robot, whose own promise came next and found nothing left. Both are
    counted now.

    s1931 (plans 1900-1983 at seed 77, a later session; robots at the high end or at either end,
    every network): after J1 two schedules were at their last round, the first witness with right's
    task1 starting at 7.7825, the other with left's C2a and right's C2b starting then. Right claimed
    task1, left C2a (urgent, in a schedule the first witness does not allow); C2a was granted, and
    C2b, due at that instant in the schedule left, had not been claimed. Where the first witness is
    at its last round too, an agent now keeps such an option only where some candidate allows it
    beside what the first witness has peers claim then (``ClaimChoice._against_last_round``).
    s2049 (plans 2000-2083 at seed 81) is the case for "only where": right's P3_1, due in the other
    schedule, fits beside left's P3_2, due in the first witness; dropped, it was lost.

    s2539 (tight plans 2400-2599 at seed 101, a third session; 10 ms + 20 ms jitter + duplicates,
    robots uniform): left claimed P2_1's start for 3.635; right, hearing it, claimed the same start
    for 3.661 in case left's was rejected. Left's was granted, its robot promised up to 8.648, which
    only schedules with right starting P2_2 or P2_3 by 3.6875 allowed; but right's claim, now sure
    to be rejected, counted as the start its robot was waiting for until 3.661, so right's next
    start came too late. A claim of mine for an event executed since holds nothing back any more."""
    doc = STRESS_1225[name]
    seed, _ = STRESS_1225_RUNS[name]
    _completes_validly(doc, seed, net, timing)
