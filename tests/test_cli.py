"""The chaski command line as a user runs it: separate processes, exit codes, JSON on stdout."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import brute
import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
FIG2 = ROOT / "plans" / "paper_fig2.yaml"


def chaski(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "chaski_core.cli", *args], capture_output=True, text=True, timeout=600, check=False
    )


def test_compile_json_reports_the_counts(tmp_path: Path) -> None:
    out = tmp_path / "fig2.compiled.json"
    proc = chaski("compile", str(FIG2), "--json", "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["plan"] == "paper-fig2-four-balls"
    assert (doc["agents"], doc["activities"], doc["events"]) == (2, 4, 10)
    assert (doc["assignments_feasible"], doc["components_feasible"]) == (5, 20)
    assert doc["constraints_compact"] < doc["constraints_component_stn"]
    assert doc["compile_seconds"] >= 0
    assert json.loads(out.read_text())["content_hash"] == doc["content_hash"]
    # the decision diagram beside the trie: S plus the constraints on its arcs, fewer than the trie's
    assert doc["constraints_diagram"] == doc["constraints_s"] + doc["diagram_records"]
    assert doc["constraints_s"] < doc["constraints_diagram"] < doc["constraints_compact"]
    assert 0 < doc["bytes_diagram"] < doc["bytes_compact"] < doc["bytes_component_stn"]


def test_compile_diagram_reports_the_counts_alone(tmp_path: Path) -> None:
    proc = chaski("compile", str(FIG2), "--diagram", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert (doc["assignments_feasible"], doc["components_feasible"]) == brute.counts(yaml.safe_load(FIG2.read_text()))
    assert 0 < doc["diagram_nodes"] < doc["components_feasible"] and "constraints_compact" not in doc
    full = json.loads(chaski("compile", str(FIG2), "--json", "--no-labels").stdout)
    keys = ("constraints_diagram", "bytes_diagram", "diagram_nodes", "diagram_arcs", "diagram_records")
    assert {k: doc[k] for k in keys} == {k: full[k] for k in keys}
    written = chaski("compile", str(FIG2), "--diagram", "--json", "-o", str(tmp_path / "x.json"))
    assert written.returncode == 0, written.stderr
    assert json.loads((tmp_path / "x.json").read_text())["format"] == "chaski-diagram/1"
    bad = yaml.safe_load(FIG2.read_text())
    bad["constraints"].append({"from": "a", "to": "b", "max": 5})
    infeasible = chaski("compile", str(_write(tmp_path, bad)), "--diagram", "--json")
    assert infeasible.returncode == 1 and json.loads(infeasible.stdout)["feasible"] is False


def _write(tmp_path: Path, doc: dict[str, Any], name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


def test_infeasible_plan_exits_1_and_names_the_conflict(tmp_path: Path) -> None:
    doc = yaml.safe_load(FIG2.read_text())
    doc["constraints"].append({"from": "a", "to": "b", "max": 5})
    proc = chaski("compile", str(_write(tmp_path, doc)), "--json")
    assert proc.returncode == 1
    out = json.loads(proc.stdout)
    assert out["feasible"] is False and "infeasible" in out["reason"]
    assert any("constraints[5]" in c for c in out["constraints"])
    human = chaski("compile", str(_write(tmp_path, doc)))
    assert human.returncode == 1 and "negative cycle" in human.stderr and "Traceback" not in human.stderr


def test_malformed_plan_exits_2_with_the_place(tmp_path: Path) -> None:
    doc = yaml.safe_load(FIG2.read_text())
    doc["activities"][2]["options"]["middle"] = [1, 2]
    proc = chaski("compile", str(_write(tmp_path, doc)))
    assert proc.returncode == 2
    assert "activities[2].options.middle" in proc.stderr and "Traceback" not in proc.stderr
    missing = chaski("compile", str(tmp_path / "nope.yaml"))
    assert missing.returncode == 2 and "cannot read" in missing.stderr


def test_simulate_check_and_replay(tmp_path: Path) -> None:
    proc = chaski("simulate", str(FIG2), "--seed", "4", "--delay-ms", "3", "--jitter-ms", "2", "--duplicate", "0.2", "--json")
    assert proc.returncode == 0, proc.stderr
    trace = json.loads(proc.stdout)
    assert trace["format"] == "chaski-trace/1" and trace["completed"] and trace["agents_agree"]
    plan = yaml.safe_load(FIG2.read_text())
    times = {e: v["time"] for e, v in trace["events"].items()}
    assert not brute.valid_execution(plan, times, trace["assignments"])
    path = tmp_path / "t.json"
    path.write_text(json.dumps(trace))
    assert chaski("check", str(FIG2), str(path)).returncode == 0
    replayed = chaski("replay", str(FIG2), str(path), "--json")
    assert replayed.returncode == 0 and json.loads(replayed.stdout) == {"accepted": True}
    trace["events"]["e"]["time"] = 30.0
    path.write_text(json.dumps(trace))
    checked = chaski("check", str(FIG2), str(path), "--json")
    assert checked.returncode == 3 and not json.loads(checked.stdout)["valid"]
    refused = chaski("replay", str(FIG2), str(path), "--json")
    assert refused.returncode == 3
    verdict = json.loads(refused.stdout)
    assert verdict["accepted"] is False and verdict["event"] == "e" and verdict["reason"]
    text = chaski("simulate", str(FIG2))
    assert text.returncode == 0 and "completed" in text.stdout


def test_simulate_lose_fails_with_a_reason_and_bad_flags_exit_2() -> None:
    lost = chaski("simulate", str(FIG2), "--lose", "left@a", "--json")
    assert lost.returncode == 1
    assert "left lost" in json.loads(lost.stdout)["reason"]
    assert chaski("simulate", str(FIG2), "--lose", "nobody@a").returncode == 2
    assert chaski("simulate", str(FIG2), "--duplicate", "2").returncode == 2


@pytest.mark.parametrize("content", ["{not json", json.dumps({"format": "chaski-trace/2"}), json.dumps([1, 2])])
def test_bad_trace_exits_2(tmp_path: Path, content: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(content)
    for cmd in ("check", "replay"):
        proc = chaski(cmd, str(FIG2), str(path))
        assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_simulate_stall_two_agents_past_the_loss_timeout_one_team_finishes(tmp_path: Path) -> None:
    plan = str(FIG2.parent / "either_does_either.yaml")
    proc = chaski("simulate", plan, "--stall", "left,right@4.7+2.5", "--loss-timeout", "1", "--seed", "3")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    assert "right declared lost by left: it stops" in proc.stdout and "all agents hold the same history" in proc.stdout
    for bad in ("left@4.7", "nobody@1+2", "left@x+2", "left@1+0"):
        refused = chaski("simulate", plan, "--stall", bad)
        assert refused.returncode == 2 and "--stall" in refused.stderr and "Traceback" not in refused.stderr, bad


def test_simulate_six_balls_on_candidates_drawn_from_the_diagram(tmp_path: Path) -> None:
    six = str(FIG2.parent / "barrett_two_arm_6balls.yaml")
    proc = chaski("simulate", six, "--candidates", "200", "--seed", "1")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    assert "200 candidates of 4902912 (drawn from the decision diagram" in proc.stdout
    assert proc.stdout.rstrip().endswith("completed (all agents hold the same history)")
    # the diagram written once and read back draws the same candidates: the same run, trace for trace
    assert chaski("compile", six, "--diagram", "-o", str(tmp_path / "six.json")).returncode == 0
    again = chaski("simulate", six, "--candidates", "200", "--seed", "1", "--compiled", str(tmp_path / "six.json"))
    assert again.returncode == 0, again.stderr
    assert _timeline(again.stdout) == _timeline(proc.stdout)
    # a trie file, or another plan's diagram, is refused in one line
    assert chaski("compile", str(FIG2), "-o", str(tmp_path / "trie.json"), "--no-labels").returncode == 0
    assert chaski("compile", str(FIG2), "--diagram", "-o", str(tmp_path / "fig2.json")).returncode == 0
    for path, says in ((tmp_path / "trie.json", "chaski-compiled/2"), (tmp_path / "fig2.json", "another plan")):
        refused = chaski("simulate", six, "--candidates", "5", "--compiled", str(path))
        assert refused.returncode == 2 and says in refused.stderr and "Traceback" not in refused.stderr
    # and a diagram where a trie is read says what to do with it
    refused = chaski("simulate", six, "--compiled", str(tmp_path / "six.json"))
    assert refused.returncode == 2 and "--candidates N" in refused.stderr


def test_simulate_six_balls_growing_its_drawn_candidates(tmp_path: Path) -> None:
    six = str(FIG2.parent / "barrett_two_arm_6balls.yaml")
    proc = chaski("simulate", six, "--candidates", "100", "--grow", "40", "--seed", "2", "--json")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    trace = tmp_path / "grown.json"
    trace.write_text(proc.stdout)
    assert chaski("check", six, str(trace)).returncode == 0  # valid by the plan's own constraints
    text = chaski("simulate", six, "--candidates", "100", "--grow", "40", "--seed", "2")
    assert text.returncode == 0 and "40 more drawn after each instant" in text.stdout
    assert re.search(r"\[left\] grew [1-9]\d* times", text.stdout), text.stdout[-1500:]
    for bad, says in ((["--grow", "3"], "--candidates N"), (["--candidates", "5", "--grow", "0"], "extra >= 1")):
        refused = chaski("simulate", six, *bad)
        assert refused.returncode == 2 and says in refused.stderr and "Traceback" not in refused.stderr, bad


def _timeline(out: str) -> list[str]:
    """The simulated run's lines, without the per-event work (a timing)."""
    return [line for line in out.splitlines() if "dispatch work" not in line]


def test_windows_and_replay_on_drawn_candidates_say_what_the_plan_allows(tmp_path: Path) -> None:
    two = str(ROOT / "plans" / "barrett_two_arm.yaml")
    run = chaski("simulate", two, "--seed", "1", "--json")  # on every component (the trie)
    assert run.returncode == 0, run.stderr
    path = tmp_path / "t.json"
    path.write_text(run.stdout)
    trace = json.loads(run.stdout)
    assert chaski("check", two, str(path)).returncode == 0  # a valid execution: the plan allows each step
    refused = chaski("replay", two, str(path), "--candidates", "20", "--json")
    assert refused.returncode == 3, refused.stdout + refused.stderr
    verdict = json.loads(refused.stdout)
    assert verdict["plan_allows"] is True and "draw more (--candidates)" in verdict["reason"]
    if "must wait for: " in verdict["reason"]:  # each event it waits for named once
        waited = [w.split(" (")[0] for w in verdict["reason"].split("must wait for: ")[1].split(";")[0].split(", ")]
        assert len(waited) == len(set(waited)), verdict["reason"]
    assert json.loads(chaski("replay", two, str(path), "--candidates", "40000", "--json").stdout) == {"accepted": True}
    # after the events up to a time, every later event of the valid trace lies in its exact window
    times = {e: v["time"] for e, v in trace["events"].items()}
    until = sorted(times.values())[6]
    shown = chaski("windows", two, str(path), "--until", str(until), "--json")
    assert shown.returncode == 0, shown.stderr
    doc = json.loads(shown.stdout)
    assert doc["consistent"] and doc["executed"] == sum(t <= until for t in times.values())
    assert set(doc["windows"]) == {e for e, t in times.items() if t > until}
    for e, (lo, hi) in doc["windows"].items():
        assert lo - 1e-6 <= times[e] <= (math.inf if hi is None else hi) + 1e-6, e
    assert "the exact window of each other event" in chaski("windows", two).stdout
    # the deadline missed: no component allows it (every one drawn here)
    trace["events"]["e"]["time"] += 100.0
    path.write_text(json.dumps(trace))
    late = json.loads(chaski("replay", two, str(path), "--candidates", "40000", "--json").stdout)
    assert late["accepted"] is False and late["event"] == "e" and late["plan_allows"] is False
    broken = chaski("windows", two, str(path), "--json")
    assert broken.returncode == 3 and json.loads(broken.stdout)["consistent"] is False
    assert chaski("windows", two, "--until", "3").returncode == 2
