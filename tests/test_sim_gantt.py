"""The Gantt renderer: event windows against hand-computed ones, hand-over pairs, the picture itself."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from chaski_core.gantt import event_windows, hand_overs, main, render_gantt
from chaski_core.plan import load_plan, parse_plan
from chaski_core.trace import parse_trace

ROOT = Path(__file__).resolve().parent.parent
TWO_ARM = ROOT / "plans" / "barrett_two_arm.yaml"

SMALL = parse_plan(
    {
        "format": "chaski-plan/1",
        "name": "small",
        "agents": ["a", "b"],
        "events": ["s", "e"],
        "activities": [{"id": "X", "options": {"a": [2, 3], "b": [5, 6]}}, {"id": "Y", "options": {"a": [1, 4]}}],
        "constraints": [{"from": "s", "to": "e", "max": 10}, {"from": "X.end", "to": "e"}, {"from": "Y.end", "to": "e"}],
    }
)


def _trace(events: dict[str, tuple[float, str]], assignments: dict[str, str]):
    return parse_trace(
        {
            "format": "chaski-trace/1",
            "plan": "small",
            "events": {e: {"time": t, "agent": a} for e, (t, a) in events.items()},
            "assignments": assignments,
        }
    )


def test_event_windows_match_the_hand_computed_ones() -> None:
    trace = _trace(
        {"s": (0, "a"), "X.start": (0, "a"), "X.end": (2.5, "a"), "Y.start": (3, "a"), "Y.end": (5, "a"), "e": (6, "a")},
        {"X": "a", "Y": "a"},
    )
    w = event_windows(SMALL, trace)
    # X then Y on agent a, e within 10 s: worked out by hand from the plan's constraints
    expected = {"s": (0, 0), "X.start": (0, 7), "X.end": (2, 3), "Y.start": (2.5, 9), "Y.end": (4, 7), "e": (5, 10)}
    assert set(w) == set(expected)
    for ev, (lo, hi) in expected.items():
        assert w[ev] == pytest.approx((lo, hi)), ev


def test_the_assignment_changes_the_windows() -> None:
    trace = _trace(
        {"s": (0, "a"), "X.start": (0, "b"), "Y.start": (0, "a"), "Y.end": (1, "a"), "X.end": (5, "b"), "e": (5, "a")},
        {"X": "b", "Y": "a"},
    )
    w = event_windows(SMALL, trace)
    assert w["X.end"] == pytest.approx((5, 6))  # b's option [5, 6]
    assert w["Y.start"] == pytest.approx((0, 9))  # concurrent with X now, not after it


def test_the_two_arm_hand_overs_are_found() -> None:
    plan = load_plan(TWO_ARM)
    out = subprocess.run(
        [sys.executable, "-m", "chaski_core.cli", "simulate", str(TWO_ARM), "--seed", "3", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    trace = parse_trace(json.loads(out.stdout))
    assert sorted(map(sorted, hand_overs(plan, trace))) == [["give_left", "take_left"], ["give_right", "take_right"]]
    w = event_windows(plan, trace)
    for ev, (t, _) in trace.events.items():  # a valid execution runs every event inside its window
        lo, hi = w[ev]
        assert lo - 1e-6 <= t <= hi + 1e-6, ev


def test_the_chart_is_written_for_complete_and_unfinished_runs(tmp_path: Path) -> None:
    full = _trace(
        {"s": (0, "a"), "X.start": (0, "a"), "X.end": (2.5, "a"), "Y.start": (3, "a"), "Y.end": (5, "a"), "e": (6, "a")},
        {"X": "a", "Y": "a"},
    )
    png = render_gantt(SMALL, full, tmp_path / "g.png")
    with Image.open(png) as img:
        assert img.size[0] > 1000 and img.size[1] > 300
    cut = _trace({"s": (0, "a"), "X.start": (0, "a")}, {"X": "a"})
    with Image.open(render_gantt(SMALL, cut, tmp_path / "cut.png")) as img:
        assert img.size[0] > 1000


def test_the_command_line_reports_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "t.json"
    bad.write_text('{"format": "nope"}')
    assert main([str(TWO_ARM), str(bad), "-o", str(tmp_path / "x.png")]) == 2
    assert "format must be 'chaski-trace/1'" in capsys.readouterr().err
