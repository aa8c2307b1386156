"""The simulated robots' timing modes: where in its commanded window each robot finishes."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from chaski_core import ica_map, load_plan
from chaski_core.cli import main
from chaski_core.dispatch import CandidateTable
from chaski_core.errors import ChaskiError
from chaski_core.sim import ROBOT_TIMINGS, SimConfig, SimResult, simulate

FIG2 = Path(__file__).resolve().parent.parent / "plans" / "paper_fig2.yaml"


@pytest.fixture(scope="module")
def table() -> CandidateTable:
    return CandidateTable.from_compiled(ica_map(load_plan(FIG2)))


def runs(table: CandidateTable, timing: str) -> list[SimResult]:
    return [simulate(table, SimConfig(seed=s, delay=0.005, jitter=0.005, robot_timing=timing)) for s in range(1, 5)]


def draws(results: list[SimResult]) -> list[tuple[str, str, float, float, float]]:
    out = [d for r in results for d in r.robot_draws]
    assert len(out) >= 4 * 4  # every run starts its four activities
    return out


def test_low_finishes_at_the_low_end(table: CandidateTable) -> None:
    for _, _, lo, _, f in draws(runs(table, "low")):
        assert f == lo


def test_high_finishes_at_the_high_end(table: CandidateTable) -> None:
    for _, _, lo, hi, f in draws(runs(table, "high")):
        assert f == (hi if math.isfinite(hi) and hi > lo else lo)


def test_ends_picks_either_end(table: CandidateTable) -> None:
    got = draws(runs(table, "ends"))
    assert all(f in (lo, hi) for _, _, lo, hi, f in got)
    assert any(f == hi > lo for _, _, lo, hi, f in got) and any(f == lo < hi for _, _, lo, hi, f in got)


def test_uniform_finishes_inside(table: CandidateTable) -> None:
    got = draws(runs(table, "uniform"))
    assert all(lo <= f <= hi for _, _, lo, hi, f in got)
    assert sum(lo < f < hi for _, _, lo, hi, f in got) > len(got) // 2


def test_robot_finish_is_where_the_trace_ends_the_activity(table: CandidateTable) -> None:
    """The robot's finish is what the dispatcher hears: the activity's end never comes before it."""
    for timing in ROBOT_TIMINGS:
        for r in runs(table, timing):
            last = {(agent, act): f for agent, act, _, _, f in r.robot_draws}
            for (_, act), f in last.items():
                end = table.plan.activity(act).end
                if end in r.trace.events:
                    assert r.trace.events[end][0] >= f - 1e-9


def test_unknown_timing_is_a_clear_error() -> None:
    with pytest.raises(ChaskiError, match="robot timing 'late': choose one of uniform, low, high, ends"):
        SimConfig(robot_timing="late")


def test_cli_flag(capsys: pytest.CaptureFixture[str]) -> None:
    outs = {}
    for timing in ("low", "high"):
        main(["simulate", str(FIG2), "--seed", "3", "--delay-ms", "0", "--robot-timing", timing])
        outs[timing] = capsys.readouterr().out
    assert outs["low"] != outs["high"]
    with pytest.raises(SystemExit) as exc:
        main(["simulate", str(FIG2), "--robot-timing", "late"])
    assert exc.value.code == 2
    assert "invalid choice: 'late'" in capsys.readouterr().err
