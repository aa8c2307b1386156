"""The plan's optional ``motions`` section: parsed and checked by the loader, errors naming the place."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml

from chaski_core import PlanError, load_plan
from chaski_core.compile import plan_hash
from chaski_core.plan import Motion, parse_plan, plan_to_dict

ROOT = Path(__file__).resolve().parent.parent
TWO_ARM = ROOT / "plans" / "barrett_two_arm.yaml"


def _doc() -> dict[str, Any]:
    return yaml.safe_load(TWO_ARM.read_text())


def _issues(doc: dict[str, Any]) -> list[str]:
    with pytest.raises(PlanError) as exc:
        parse_plan(doc, "p.yaml")
    return [str(i) for i in exc.value.issues]


def test_the_two_arm_plan_maps_every_activity_to_a_motion() -> None:
    plan = load_plan(TWO_ARM)
    assert set(plan.motions) == {a.id for a in plan.activities}
    assert plan.motions["loc3"] == Motion("remove_ball", {"location": 3})
    assert plan.motions["take_left"] == Motion("take", {"partner": "give_left"})


def test_motions_round_trip_and_a_plan_without_them_keeps_its_hash() -> None:
    plan = load_plan(TWO_ARM)
    again = parse_plan(plan_to_dict(plan))
    assert again.motions == plan.motions
    doc = _doc()
    del doc["motions"]
    bare = parse_plan(doc)
    assert "motions" not in plan_to_dict(bare)
    assert bare.motions == {}
    assert plan_hash(bare) != plan_hash(plan)  # the robots' instructions are part of the plan agents agree on


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda m: m.update(loc9={"motion": "remove_ball", "location": 9}), "motions.loc9: no activity 'loc9' in the plan"),
        (
            lambda m: m.update(loc1={"motion": "throw_ball"}),
            "motions.loc1.motion: unknown motion 'throw_ball'; motions: give, pick_striped",
        ),
        (lambda m: m.update(loc1={"location": 1}), "motions.loc1.motion: missing; motions:"),
        (lambda m: m.update(loc1={"motion": "remove_ball"}), "motions.loc1: remove_ball needs location"),
        (lambda m: m.update(loc1={"motion": "remove_ball", "location": 0}), "motions.loc1.location: must be a location number"),
        (
            lambda m: m.update(loc1={"motion": "remove_ball", "location": True}),
            "motions.loc1.location: must be a location number",
        ),
        (
            lambda m: m.update(loc1={"motion": "remove_ball", "location": 1, "speed": 2}),
            "motions.loc1.speed: unknown parameter of remove_ball; it takes location",
        ),
        (
            lambda m: m.update(pick_striped_left={"motion": "pick_striped", "ball": 1}),
            "motions.pick_striped_left.ball: unknown parameter of pick_striped; it takes no parameters",
        ),
        (
            lambda m: m.update(loc2={"motion": "remove_ball", "location": 1}),
            "motions.loc2.location: location 1 is already emptied by loc1",
        ),
        (
            lambda m: m.update(take_left={"motion": "take", "partner": "nowhere"}),
            "motions.take_left.partner: must name an activity of the plan",
        ),
        (
            lambda m: m.update(take_left={"motion": "give", "partner": "give_left"}),
            "motions.give_left.partner: take_left must have motion take",
        ),
        (
            lambda m: m.update(take_left={"motion": "take", "partner": "give_right"}),
            "motions.give_left.partner: take_left names 'give_right' as its partner",
        ),
        (lambda m: m.clear() or m.update(x=1), "motions.x: no activity 'x'"),
    ],
)
def test_bad_motions_are_rejected_naming_the_place(edit: Any, expected: str) -> None:
    doc = _doc()
    edit(doc["motions"])
    found = _issues(doc)
    assert any(expected in i for i in found), found


def test_a_hand_over_needs_two_different_agents() -> None:
    doc = _doc()
    for act in doc["activities"]:
        if act["id"] == "take_left":
            act["options"] = {"left": [5, 7], "right": [5, 7]}
    assert any("a hand-over needs two agents, but left may do both" in i for i in _issues(doc))


def test_motions_must_be_a_mapping() -> None:
    doc = copy.deepcopy(_doc())
    doc["motions"] = ["loc1"]
    assert any(i.startswith("motions: must map activity ids to motions") for i in _issues(doc))
