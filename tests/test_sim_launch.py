"""The scenario end to end: the PyBullet simulator and two agent processes over real DDS, started
by ``chaski launch PLAN --robot sim``; the traces are checked against the plan's own semantics
(chaski_core.trace.check_trace) and the world by the simulator's world check.

These runs go at real time (--rate 1): on a busy 2-core machine the agents' first dispatcher calls
take about a second of wall time, which a faster clock turns into lost plan time."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("chaski_msgs_py.action")
pytest.importorskip("pybullet")

from chaski_core.plan import load_plan
from chaski_core.trace import check_trace, load_trace

ROOT = Path(__file__).resolve().parent.parent
PLAN_PATH = ROOT / "plans" / "barrett_two_arm.yaml"
PLAN = load_plan(PLAN_PATH)
CHASKI = str(Path(sys.executable).parent / "chaski")
SHARED = ("loc1", "loc2", "loc3", "loc4")


def _launch(out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    cmd = [CHASKI, "launch", str(PLAN_PATH), "--robot", "sim", "--rate", "1", "--settle-ms", "500", "--loss-timeout", "10"]
    return subprocess.run([*cmd, "--out", str(out), "--quiet", *extra], capture_output=True, text=True, timeout=400, check=False)


def _valid_traces(out: Path):
    traces = [load_trace(out / f"{a}.trace.json") for a in PLAN.agents]
    for t in traces:
        assert check_trace(PLAN, t) == []
    assert traces[0].events == traces[1].events and traces[0].assignments == traces[1].assignments
    return traces[0]


def test_the_two_arm_scenario_runs_on_the_simulator_and_passes_the_world_check(tmp_path: Path) -> None:
    run = _launch(tmp_path)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    trace = _valid_traces(tmp_path)
    check = json.loads((tmp_path / "world_check.json").read_text())
    assert check["ok"], check
    # independent of the check's code: each shared ball lies in the bin of the arm the trace assigned
    balls = check["details"]["details"]
    for act in SHARED:
        k = PLAN.motions[act].params["location"]
        assert balls[f"ball{k}"]["bin"] == trace.assignments[act]
    assert balls["striped_left"]["bin"] == "right" and balls["striped_right"]["bin"] == "left"
    for name in ("scene_start.png", "scene_end.png", "scene.gif"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_a_slowed_arm_within_what_the_windows_allow_still_completes(tmp_path: Path) -> None:
    run = _launch(tmp_path, "--slow", "left=1.1")
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    trace = _valid_traces(tmp_path)
    assert json.loads((tmp_path / "world_check.json").read_text())["ok"]
    # left really was slower: each of its activities lasted at least 1.1 x the plan's shortest
    t = {e: v[0] for e, v in trace.events.items()}
    for act in PLAN.activities:
        agent = trace.assignments[act.id]
        if agent == "left" and act.id in SHARED:
            assert t[act.end] - t[act.start] >= 1.1 * act.options["left"][0] - 0.05, act.id


def test_an_arm_slowed_past_what_the_plan_allows_fails_cleanly(tmp_path: Path) -> None:
    run = _launch(tmp_path, "--slow", "left=1.7")
    assert run.returncode != 0
    summary = json.loads((tmp_path / "launch.json").read_text())
    assert not summary["ok"]
    reasons = " ".join(summary["reasons"]) + json.dumps(summary["agents"])
    assert "after its window" in reasons or "robot failed" in reasons, reasons
    assert "Traceback" not in (tmp_path / "sim.log").read_text()
