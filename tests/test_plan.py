"""The plan loader: defaults as the spec says, and a clear error for every kind of bad input."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from chaski_core import PlanError, load_plan, parse_plan
from chaski_core.plan import plan_to_dict

ROOT = Path(__file__).resolve().parent.parent

GOOD: dict[str, Any] = {
    "format": "chaski-plan/1",
    "name": "t",
    "agents": ["left", "right"],
    "events": ["e"],
    "activities": [
        {"id": "A", "options": {"left": [1, 2], "right": [3, 4]}},
        {"id": "B", "start": "b0", "end": "b1", "options": {"right": [0, 5]}},
    ],
    "constraints": [{"from": "s", "to": "e", "max": 20}, {"from": "A.end", "to": "e"}, {"from": "b1", "to": "e", "min": None}],
}


def test_defaults_follow_the_spec() -> None:
    plan = parse_plan(GOOD, "good.yaml")
    assert plan.epoch == "s"
    assert plan.events == ("s", "e", "A.start", "A.end", "b0", "b1")
    a = plan.activity("A")
    assert (a.start, a.end) == ("A.start", "A.end")
    assert a.hull == (1.0, 4.0)
    c0, c1, c2 = plan.constraints
    assert (c0.lo, c0.hi) == (0.0, 20.0)
    assert (c1.lo, c1.hi) == (0.0, math.inf)
    assert (c2.lo, c2.hi) == (-math.inf, math.inf)
    assert plan.free_events == ("s", "e")
    assert plan.assignment_count() == 2


def test_round_trip_through_dict_and_json() -> None:
    plan = parse_plan(GOOD)
    again = parse_plan(json.loads(json.dumps(plan_to_dict(plan))))
    assert plan_to_dict(again) == plan_to_dict(plan)
    assert again.events == plan.events


@pytest.mark.parametrize("name", ["paper_fig2.yaml", "barrett_two_arm.yaml"])
def test_shipped_plans_load(name: str) -> None:
    plan = load_plan(ROOT / "plans" / name)
    assert plan.agents == ("left", "right")
    assert "e" in plan.events


def _broken(path: str, value: Any) -> dict[str, Any]:
    """GOOD with the item at a dotted path replaced (or deleted when value is ...)."""
    doc = copy.deepcopy(GOOD)
    keys: list[Any] = [int(k) if k.isdigit() else k for k in path.split(".")]
    node: Any = doc
    for k in keys[:-1]:
        node = node[k]
    if value is ...:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return doc


BAD = [
    ("format", ..., "format", "missing"),
    ("format", "chaski-plan/2", "format", "unknown format"),
    ("name", ..., "name", "missing"),
    ("agents", ["left", "left"], "agents[1]", "duplicate agent"),
    ("agents", ["Left"], "agents[0]", "bad agent name"),
    ("agents", [], "agents", "non-empty"),
    ("activities.1.id", "A", "activities[1].id", "duplicate activity id"),
    ("activities.1.start", "e", "activities[1].start", "duplicate event name"),
    ("activities.0.options", {"left": [1, 2], "middle": [1, 2]}, "activities[0].options.middle", "not in the plan's agents"),
    ("activities.0.options", {"left": [3, 2]}, "activities[0].options.left", "min 3 > max 2"),
    ("activities.0.options", {"left": [-1, 2]}, "activities[0].options.left", "negative duration"),
    ("activities.0.options", {"left": [1, math.inf]}, "activities[0].options.left", "finite"),
    ("activities.0.options", {"left": [1]}, "activities[0].options.left", "[min, max]"),
    ("activities.0.options", {"left": ["1", 2]}, "activities[0].options.left", "two numbers"),
    ("activities.0.options", {}, "activities[0].options", "at least one agent"),
    ("activities.0.options", ..., "activities[0].options", "at least one agent"),
    ("constraints.0.to", "nowhere", "constraints[0].to", "undeclared event 'nowhere'"),
    ("constraints.0.from", ..., "constraints[0].from", "missing"),
    ("constraints.0.max", "twenty", "constraints[0].max", "must be a number"),
    ("constraints.0.max", True, "constraints[0].max", "must be a number"),
    ("constraints.0.min", 30, "constraints[0]", "min 30 > max 20"),
    ("constraints.0.to", "s", "constraints[0]", "same event"),
    ("activities.0.colour", "red", "activities[0].colour", "unknown key"),
    ("agents", "left", "agents", "list"),
]


@pytest.mark.parametrize(("path", "value", "place", "words"), BAD, ids=[f"{b[0]}={b[1]!r}" for b in BAD])
def test_bad_input_names_the_place_and_the_problem(path: str, value: Any, place: str, words: str) -> None:
    with pytest.raises(PlanError) as info:
        parse_plan(_broken(path, value), "bad.yaml")
    err = info.value
    assert any(i.place == place and words in i.message for i in err.issues), [str(i) for i in err.issues]
    assert str(err).startswith("bad.yaml: ")


def test_all_problems_are_reported_together() -> None:
    doc = _broken("agents", ["left", "Left"])
    doc["constraints"].append({"from": "zzz", "to": "e"})
    with pytest.raises(PlanError) as info:
        parse_plan(doc, "bad.yaml")
    places = {i.place for i in info.value.issues}
    assert {"agents[1]", "constraints[3].from"} <= places


def test_files_yaml_json_and_unreadable(tmp_path: Path) -> None:
    y = tmp_path / "p.yaml"
    y.write_text(yaml.safe_dump(GOOD))
    j = tmp_path / "p.json"
    j.write_text(json.dumps(GOOD))
    assert load_plan(y).events == load_plan(j).events
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: [unclosed\n")
    with pytest.raises(PlanError, match="not valid YAML"):
        load_plan(bad)
    with pytest.raises(PlanError, match="cannot read"):
        load_plan(tmp_path / "missing.yaml")
    top = tmp_path / "list.yaml"
    top.write_text("- 1\n- 2\n")
    with pytest.raises(PlanError, match="mapping at top level"):
        load_plan(top)
