"""A slowed arm, in one process with real physics (``chaski_sim.team``: a Dispatcher per agent, the
PyBullet workcell as every robot, no DDS), on plans/barrett_two_arm_slow.yaml (the paper's
scenario with windows wide enough for a slowed arm; the shipped plan's allow at most ~x1.19).

Where the plan's windows allow the slowing, the plan completes with a valid trace and the other
arm executes more of the shared balls than it does when neither arm is slowed; slowed past them
(the arm's best time times the factor exceeds an activity's maximum that only it can do), the run
ends with a failure that names the activity, never a traceback or a hang.
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("pybullet")

from chaski_core.compile import ica_map
from chaski_core.dispatch import CandidateTable
from chaski_core.errors import ChaskiError
from chaski_core.plan import Plan, load_plan
from chaski_core.trace import Trace, check_trace
from chaski_sim.team import TeamResult, main, run_team
from chaski_sim.workcell import Workcell

ROOT = Path(__file__).resolve().parent.parent
PLAN = load_plan(ROOT / "plans" / "barrett_two_arm_slow.yaml")
SETTLE = 0.5  # as in `make demo` (--settle-ms 500)
SLOW = 2.5  # inside every window of the slowed arm's own work: 4 x 2.5 <= 12 - D, 5 x 2.5 <= 15 - 2D
TOO_SLOW = 3.2  # past the plan: 4 x 3.2 > 12, the slowed arm's striped pick cannot end inside [4, 12]


def shared_by(plan: Plan, trace: Trace) -> dict[str, int]:
    """How many activities with a choice of agent each agent did: it executed both their events."""
    count = dict.fromkeys(plan.agents, 0)
    for act in plan.activities:
        if len(act.options) > 1 and act.start in trace.events and act.end in trace.events:
            (_, a), (_, b) = trace.events[act.start], trace.events[act.end]
            assert a == b, f"{act.id} started by {a} and ended by {b}"
            count[a] += 1
    return count


def other(agent: str) -> str:
    return next(a for a in PLAN.agents if a != agent)


@pytest.fixture(scope="module")
def table() -> CandidateTable:
    return CandidateTable.from_compiled(ica_map(PLAN))


@pytest.fixture(scope="module")
def unslowed(table: CandidateTable) -> TeamResult:
    return run_team(PLAN, settle=SETTLE, table=table)


def _completed(plan: Plan, r: TeamResult) -> None:
    assert r.completed, r.reason
    assert check_trace(plan, r.trace) == []
    assert set(r.trace.events) == {e for e in plan.events} | {x for a in plan.activities for x in (a.start, a.end)}
    assert r.world_check["ok"], r.world_check["problems"]
    assert all(o.success for o in r.outcomes)


def test_unslowed_the_shared_balls_are_split_evenly(unslowed: TeamResult) -> None:
    _completed(PLAN, unslowed)
    assert shared_by(PLAN, unslowed.trace) == {"left": 2, "right": 2}


@pytest.mark.parametrize("arm", ["left", "right"])
def test_a_slowed_arm_completes_and_the_other_takes_more_shared_work(
    table: CandidateTable, unslowed: TeamResult, arm: str
) -> None:
    r = run_team(PLAN, slow={arm: SLOW}, settle=SETTLE, table=table)
    _completed(PLAN, r)
    got, before = shared_by(PLAN, r.trace), shared_by(PLAN, unslowed.trace)
    assert got[other(arm)] > before[other(arm)]
    assert got[other(arm)] > got[arm]
    # the slowed arm really was slow: every activity it did lasted at least its best time times the
    # factor (its end comes after its robot is done), inside the plan's bounds (check_trace above)
    for act in PLAN.activities:
        start, end = r.trace.events[act.start], r.trace.events[act.end]
        if start[1] == arm:
            assert end[0] - start[0] >= SLOW * act.options[arm][0] - 1e-6, act.id
    assert r.sim_time > unslowed.sim_time


def test_slowed_past_the_plan_fails_cleanly_with_the_reason(table: CandidateTable) -> None:
    r = run_team(PLAN, slow={"left": TOO_SLOW}, settle=SETTLE, table=table)
    assert not r.completed
    assert r.reason is not None
    assert "pick_striped_left" in r.reason and "still moving at its window's end" in r.reason
    # the arm's pace: 4 s of best time times the factor, from the pick's start
    start = r.trace.events["pick_striped_left.start"][0]
    assert f"(slow x{TOO_SLOW:g}) done at {start + 4 * TOO_SLOW:.3f}" in r.reason
    assert all(o.success for o in r.outcomes)  # nothing else failed
    # it ends at the missed deadline, not at a horizon: the pick's latest end (12 s after its start)
    assert r.sim_time <= start + 12 + 2 * SETTLE
    assert not r.world_check["ok"]


def test_bad_arguments_are_clear_errors(table: CandidateTable) -> None:
    with pytest.raises(ChaskiError, match="not one of the plan's agents"):
        run_team(PLAN, slow={"middle": 2.0}, table=table)
    with pytest.raises(ChaskiError, match="message delay"):
        run_team(PLAN, settle=0.5, delay=0.5, table=table)


def test_the_command_line_names_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    plan = str(ROOT / "plans" / "barrett_two_arm_slow.yaml")
    assert main([plan, "--slow", "middle=2"]) == 2
    assert "'middle' is not one of the plan's agents" in capsys.readouterr().err
    assert main([plan, "--slow", "left=fast"]) == 2
    assert "need ARM=FACTOR with a positive number" in capsys.readouterr().err


def test_what_a_slow_factor_puts_past_the_plan_is_named_up_front() -> None:
    def reach(factor: float) -> list[str]:
        wc = Workcell(PLAN, slow={"left": factor})
        try:
            return wc.out_of_reach()
        finally:
            wc.close()

    assert reach(SLOW) == []  # the x2.5 runs above complete
    past = reach(TOO_SLOW)
    # by the plan's own numbers: best time x 3.2 over the maximum, for every option of left's
    want = {a.id for a in PLAN.activities if "left" in a.options and TOO_SLOW * a.options["left"][0] > a.options["left"][1]}
    assert {line.split(":")[0] for line in past} == want
    assert (
        "pick_striped_left: only left can do it, in 4 s x 3.2 = 12.8 s, over its 12 s maximum: the plan cannot complete" in past
    )
    assert any(line.startswith("loc1: left needs") and "a run that gives it left fails" in line for line in past)
