"""The plan families: they parse, have the shapes they claim, and their deadlines are what the
module promises, checked against the brute-force oracle (tests/brute.py), not against ICA-MAP."""

from __future__ import annotations

import itertools
import math
import random
from typing import Any

import pytest
from brute import end_of, iter_feasible_components, sample_schedule, start_of, valid_execution

from chaski_core import parse_plan
from chaski_core.bench import random_plan
from chaski_core.families import (
    DELTA,
    FAMILIES,
    GRID,
    TIGHT_DELTA,
    concurrent,
    deadline_of,
    generate,
    margin_plan,
    milestones,
    min_deadline,
    paper,
    three,
    with_deadline,
)
from chaski_core.families import main as families_main

Doc = dict[str, Any]


def brute_feasible(doc: Doc) -> bool:
    return next(iter_feasible_components(doc), None) is not None


# Plans small enough for the oracle to exhaust (it proves infeasibility by trying every component).
SMALL: list[tuple[str, Doc, float, float]] = [
    *[("paper", paper(s, k=2, handover=True, private=0), DELTA, 0.2) for s in range(3)],
    *[("paper", paper(s, k=3, handover=False, private=1), DELTA, 0.2) for s in range(3, 5)],
    *[("milestones", milestones(s, phases=2, per_phase=2), DELTA, 0.2) for s in range(3)],
    ("milestones", milestones(7, phases=3, per_phase=1), DELTA, 0.2),
    *[("three", three(s, k=3, handover=False), DELTA, 0.2) for s in range(2)],
    ("three", three(5, k=2, handover=True), DELTA, 0.2),
    *[("tight", generate("tight", s), TIGHT_DELTA, 0.02) for s in (0, 1, 3, 4)],
    *[("concurrent", concurrent(s, pairs=1), DELTA, 0.2) for s in range(3)],
]


@pytest.mark.parametrize("family", list(FAMILIES))
def test_every_family_parses_and_is_seeded(family: str) -> None:
    for seed in range(6):
        doc = generate(family, seed)
        plan = parse_plan(doc, doc["name"])
        assert plan.activities
        assert generate(family, seed) == doc  # the same seed draws the same plan
    assert len({generate(family, s)["name"] + str(generate(family, s)["activities"]) for s in range(6)}) > 3


def test_unknown_family_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="unknown plan family 'nope'; families: paper"):
        generate("nope", 0)


@pytest.mark.parametrize(("family", "doc", "delta", "slack"), SMALL, ids=[f"{f}-{d['name']}" for f, d, _, _ in SMALL])
def test_deadline_is_the_least_margin_deadline_plus_slack(family: str, doc: Doc, delta: float, slack: float) -> None:
    assert brute_feasible(doc), "the generated plan itself must be feasible"
    margin = margin_plan(doc, delta)
    least = min_deadline(doc, delta)
    assert least is not None
    # exactly the least: the oracle finds the margin plan feasible there and not one grid step before
    assert brute_feasible(with_deadline(margin, least))
    assert not brute_feasible(with_deadline(margin, least - GRID))
    assert least <= deadline_of(doc) <= least * (1 + slack) + GRID
    assert brute_feasible(margin)  # at the plan's own deadline the margin plan is feasible too


@pytest.mark.parametrize(("family", "doc", "delta", "slack"), SMALL, ids=[f"{f}-{d['name']}" for f, d, _, _ in SMALL])
def test_margin_schedules_leave_delta_at_every_waiting_step(family: str, doc: Doc, delta: float, slack: float) -> None:
    """The module's argument, checked on sampled schedules: a schedule of the margin plan with
    every end moved delta earlier is an execution of the plan in which every waiting step
    (start after the epoch, after the agent's previous activity, after a constraint's source
    with a non-negative minimum, an end after its robot's minimum duration) leaves at least delta."""
    margin = margin_plan(doc, delta)
    rng = random.Random(0)
    ends = {end_of(a) for a in doc["activities"]}
    acts = {a["id"]: a for a in doc["activities"]}
    components = list(itertools.islice(iter_feasible_components(margin), 6))
    assert components
    for assignment, orders in components:
        for _ in range(3):
            times = sample_schedule(margin, assignment, orders, rng)
            real = {e: t - delta if e in ends else t for e, t in times.items()}
            assert valid_execution(doc, real, assignment) == []
            for a in doc["activities"]:
                assert real[start_of(a)] - real["s"] >= delta
                lo = a["options"][assignment[a["id"]]][0]
                assert real[end_of(a)] - real[start_of(a)] >= lo + delta  # its robot can be done delta before the end
            for order in orders.values():
                for x, y in itertools.pairwise(order):
                    assert real[start_of(acts[y])] - real[end_of(acts[x])] >= delta
            for c in doc["constraints"]:
                lo, hi = c.get("min", 0), c.get("max")
                if lo is not None and lo >= 0 and not (lo == 0 and hi == 0):
                    assert real[c["to"]] - real[c["from"]] >= lo + delta


def test_paper_shape() -> None:
    docs = [paper(s) for s in range(12)]
    for doc in docs:
        assert doc["agents"] == ["left", "right"] and doc["events"] == ["e"]
        balls = [a for a in doc["activities"] if a["id"].startswith("RB")]
        assert 2 <= len(balls) <= 4
        for ball in balls:
            lo_l, lo_r = ball["options"]["left"][0], ball["options"]["right"][0]
            assert lo_l != lo_r  # one arm is nearer, and faster
        pairs = {(c["from"], c["to"]) for c in doc["constraints"]}
        assert all((end_of(a), "e") in pairs for a in doc["activities"])  # every activity ends before the deadline
    with_handover = [d for d in docs if any(a["id"] == "give_ball" for a in d["activities"])]
    assert with_handover
    for doc in with_handover:
        ids = {a["id"]: a for a in doc["activities"]}
        giver, taker = next(iter(ids["give_ball"]["options"])), next(iter(ids["take_ball"]["options"]))
        assert giver != taker and list(ids["pick_ball"]["options"]) == [giver]
        zero = {(c["from"], c["to"]) for c in doc["constraints"] if c["min"] == 0 and c["max"] == 0}
        assert zero == {("give_ball.start", "take_ball.start"), ("give_ball.end", "take_ball.end")}
    assert any(any(a["id"].startswith("task") for a in d["activities"]) for d in docs)  # private tasks
    slacks = [deadline_of(d) / min_deadline(d, DELTA) - 1 for d in docs[:8]]  # type: ignore[operator]
    assert all(-1e-9 <= s <= 0.2 + GRID for s in slacks) and max(slacks) > 0.05


def test_milestones_shape() -> None:
    for seed in range(10):
        doc = milestones(seed)
        assert len(doc["events"]) >= 2
        assert any((c["min"] or 0) < 0 for c in doc["constraints"])  # negative minimums
        assert doc["constraints"][0]["to"] == doc["events"][-1]


def test_three_agent_shape() -> None:
    docs = [three(s) for s in range(10)]
    assert all(d["agents"] == ["left", "right", "third"] for d in docs)
    assert any(len(a["options"]) == 3 for d in docs for a in d["activities"])
    assert any(any(a["id"] == "give_ball" for a in d["activities"]) for d in docs)
    used = {ag for d in docs for a in d["activities"] for ag in a["options"]}
    assert used == {"left", "right", "third"}


def test_concurrent_shape_runs_two_robots_at_once() -> None:
    # by the oracle: in every plan some feasible component has a pair on two agents, overlapping in
    # time in a sampled schedule, its ends within the band of the joint task's constraints
    rng = random.Random(0)
    agents = set()
    for seed in range(10):
        doc = concurrent(seed)
        agents.add(len(doc["agents"]))
        ids = [a["id"] for a in doc["activities"]]
        assert "C1a" in ids and "C1b" in ids and "J1" in ids
        band = {(c["from"], c["to"]): c["max"] for c in doc["constraints"]}
        assert 1 <= band[("C1a.end", "J1.start")] == band[("C1b.end", "J1.start")] <= 3
        overlapped = False
        for assignment, orders in itertools.islice(iter_feasible_components(doc), 20):
            if assignment["C1a"] == assignment["C1b"]:
                continue
            times = sample_schedule(doc, assignment, orders, rng)
            assert valid_execution(doc, times, assignment) == []
            a0, a1, b0, b1 = times["C1a.start"], times["C1a.end"], times["C1b.start"], times["C1b.end"]
            overlapped |= max(a0, b0) < min(a1, b1)
        assert overlapped, doc["name"]
    assert agents == {2, 3}


def test_tight_has_at_most_two_percent_slack() -> None:
    shapes = set()
    for seed in range(6):
        doc = generate("tight", seed)
        least = min_deadline(doc, TIGHT_DELTA)
        assert least is not None and least <= deadline_of(doc) <= least * 1.02 + GRID
        shapes.add(doc["name"].split("-")[1])
    assert shapes == {"paper", "milestones"}


def test_random_family_is_the_bench_generator() -> None:
    for seed in range(8):
        assert generate("random", seed) == random_plan(3 + seed % 4, 2 + seed % 2, seed)


def test_min_deadline_is_none_when_nothing_fits() -> None:
    doc = paper(0, k=2, handover=False, private=0)
    # a ball that must start within 1 s of the other, on the same agent only, longer than 1 s: no order fits
    doc["activities"] = [{"id": a["id"], "options": {"left": [3.0, 4.0]}} for a in doc["activities"]]
    doc["constraints"].append({"from": "RB1.start", "to": "RB2.start", "min": -1.0, "max": 1.0})
    assert not brute_feasible(with_deadline(doc, 1000.0))
    assert min_deadline(doc, DELTA) is None


def test_module_main_prints_the_plan(capsys: pytest.CaptureFixture[str]) -> None:
    import yaml

    assert families_main(["three", "4"]) == 0
    assert yaml.safe_load(capsys.readouterr().out) == generate("three", 4)
    assert families_main(["three"]) == 2
    assert families_main(["bogus", "1"]) == 2
    assert "unknown plan family" in capsys.readouterr().err
    assert math.isfinite(deadline_of(generate("three", 4)))
