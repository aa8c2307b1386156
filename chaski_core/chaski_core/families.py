"""Seeded plan families of different shapes, for stressing the dispatcher (chaski-plan/1 documents).

Families (``FAMILIES``; ``generate(family, seed)``):

* ``paper``: the paper's style: k balls each removable by either arm, the nearer arm faster,
  an optional hand-over (give and take linked start to start and end to end by zero-width
  constraints, as in ``plans/barrett_two_arm.yaml``, after the giver's private pick), private
  tasks, and a deadline milestone with 0-20% slack;
* ``milestones``: phases separated by several milestones, negative minimums between the starts
  of activities of one phase (either may go first), a deadline on the last milestone;
* ``three``: three agents, balls each doable by two or three of them, a hand-over or a private
  task (or neither), a deadline;
* ``tight``: the ``paper`` or ``milestones`` shape with 0-2% slack over a margin just above the
  settle intervals the stress uses;
* ``random``: ``chaski_core.bench.random_plan`` structured plans (3-6 activities, 2-3 agents;
  some are infeasible, and their deadlines are not chosen with the settle interval in mind);
* ``concurrent``: robots running at once: pairs of activities with wide durations whose starts
  are close and whose ends must meet within a band of 1-3 s (a joint task starts after both, at
  most that long after each), so one robot is started while the other's finish is still open;
  2 or 3 agents, a deadline.

Slack. Every claim needs the settle interval D of notice, so an event that waits for an event of
another claim comes at least D after it. A deadline is "feasible with s% slack" here when it is
(1 + s) times the least deadline of the *margin plan* (``margin_plan``): the plan in which every
waiting step (an activity start after the epoch, after the agent's previous activity, or after a
constraint's source with a non-negative minimum; an activity's end after its robot is done) takes
``delta`` more. A schedule of the margin plan, with every end event moved ``delta`` earlier, is a
schedule of the plan in which every such step leaves at least ``delta`` and every activity lasts
at least ``delta`` more than its minimum (so its robot can be done ``delta`` before its end); so
with D < ``delta`` the plans are feasible under the settle interval by construction. ``min_deadline`` finds that least deadline exactly (bisection on a
1/16 s grid with ICA-MAP as the feasibility test; every bound is on that grid).
"""

from __future__ import annotations

import copy
import itertools
import math
import random
from collections.abc import Callable
from typing import Any

from .bench import random_plan
from .compile import ica_map
from .errors import InfeasiblePlanError
from .plan import parse_plan

__all__ = [
    "DELTA",
    "FAMILIES",
    "GRID",
    "TIGHT_DELTA",
    "deadline_of",
    "generate",
    "margin_plan",
    "min_deadline",
    "with_deadline",
]

#: Resolution of every bound the families write (seconds): dyadic, so float sums stay exact.
GRID = 1 / 16
#: Margin per waiting step in the loose families (above the stress's largest D, 40 ms).
DELTA = 0.125
#: Margin per waiting step in ``tight``: just above 40 ms.
TIGHT_DELTA = 0.0625

Doc = dict[str, Any]


def _up(x: float) -> float:
    return math.ceil(x / GRID - 1e-9) * GRID


def deadline_of(doc: Doc) -> float:
    """The plan's deadline: the ``max`` of ``constraints[0]``, from the epoch to the final milestone."""
    return float(doc["constraints"][0]["max"])


def with_deadline(doc: Doc, deadline: float) -> Doc:
    """A copy of ``doc`` whose deadline (``constraints[0].max``) is ``deadline``."""
    out = copy.deepcopy(doc)
    out["constraints"][0]["max"] = deadline
    return out


def _is_end(doc: Doc, event: str) -> bool:
    return any(a.get("end", f"{a['id']}.end") == event for a in doc["activities"])


def margin_plan(doc: Doc, delta: float) -> Doc:
    """The plan with ``delta`` added to every waiting step (see the module docstring).

    Its schedules are the plan's schedules with every end event ``delta`` later: durations
    [lo + 2 delta, hi + delta] (the robot's delta before the end, and the shift); a constraint
    x -> y shifted by delta * (end(y) - end(x)), and its minimum raised by delta where it is >= 0
    (except zero-width simultaneity); every start at least delta after the epoch. Needs every
    duration window at least delta wide.
    """
    out = copy.deepcopy(doc)
    for act in out["activities"]:
        act["options"] = {a: [lo + 2 * delta, hi + delta] for a, (lo, hi) in act["options"].items()}
    epoch = out.get("epoch", "s")
    for con in out["constraints"]:
        lo = con.get("min", 0)
        hi = con.get("max")
        shift = delta * (_is_end(doc, con["to"]) - _is_end(doc, con["from"]))
        wait = delta if lo is not None and lo >= 0 and not (lo == 0 and hi == 0) else 0.0
        if lo is not None:
            con["min"] = lo + shift + wait
        if hi is not None:
            con["max"] = hi + shift
    out["constraints"] += [{"from": epoch, "to": a.get("start", f"{a['id']}.start"), "min": delta} for a in out["activities"]]
    return out


def _feasible(doc: Doc) -> bool:
    try:
        ica_map(parse_plan(doc, doc.get("name", "<family>")))
    except InfeasiblePlanError:
        return False
    return True


def min_deadline(doc: Doc, delta: float, feasible: Callable[[Doc], bool] = _feasible) -> float | None:
    """The least deadline on the 1/16 s grid at which ``margin_plan(doc, delta)`` is feasible
    (None if none is, whatever the deadline)."""
    margin = margin_plan(doc, delta)
    total: float = sum(max(hi for _, hi in a["options"].values()) for a in margin["activities"])
    total += sum(abs(c.get("min") or 0) for c in margin["constraints"][1:])
    hi_units = math.ceil((total + 1) / GRID)
    if not feasible(with_deadline(margin, hi_units * GRID)):
        return None
    lo_units = 0  # infeasible: every start is >= delta after the epoch
    while hi_units - lo_units > 1:
        mid = (lo_units + hi_units) // 2
        if feasible(with_deadline(margin, mid * GRID)):
            hi_units = mid
        else:
            lo_units = mid
    return hi_units * GRID


def _finish(doc: Doc, rng: random.Random, delta: float, slack: tuple[float, float]) -> Doc:
    """Set the deadline to (1 + slack) times the least one that leaves ``delta`` per waiting step."""
    least = min_deadline(doc, delta)
    if least is None:  # the shape itself is infeasible (cannot happen for the shapes below)
        raise ValueError(f"{doc['name']}: no deadline makes the margin plan feasible")
    s = rng.uniform(*slack)
    doc["constraints"][0]["max"] = _up(least * (1 + s))
    doc["name"] += f"-slack{round(100 * s)}"
    return doc


def _doc(name: str, agents: list[str], milestones: list[str]) -> Doc:
    return {
        "format": "chaski-plan/1",
        "name": name,
        "agents": agents,
        "epoch": "s",
        "events": milestones,
        "activities": [],
        # constraints[0] is the deadline; its max is set by _finish
        "constraints": [{"from": "s", "to": milestones[-1], "min": 0, "max": None}],
    }


def _window(rng: random.Random, lo: tuple[int, int], width: tuple[int, int]) -> list[float]:
    a = rng.randint(*lo)
    return [float(a), float(a + rng.randint(*width))]


def _add(doc: Doc, act_id: str, options: dict[str, list[float]]) -> None:
    doc["activities"].append({"id": act_id, "options": options})


def _con(doc: Doc, source: str, target: str, lo: float | None = 0.0, hi: float | None = None) -> None:
    doc["constraints"].append({"from": source, "to": target, "min": lo, "max": hi})


def _balls(doc: Doc, rng: random.Random, k: int, agents: list[str], per_ball: tuple[int, int]) -> None:
    """k balls: each doable by ``per_ball`` agents; the nearest is fastest, the others slower."""
    for i in range(1, k + 1):
        able = rng.sample(agents, rng.randint(*per_ball))
        near = _window(rng, (5, 9), (1, 3))
        options = {able[0]: near}
        for other in able[1:]:
            lo = near[0] + rng.randint(2, 4)
            options[other] = [lo, lo + rng.randint(1, 3)]
        _add(doc, f"RB{i}", dict(sorted(options.items(), key=lambda kv: agents.index(kv[0]))))


def _handover(doc: Doc, rng: random.Random, tag: str, giver: str, taker: str) -> None:
    """The giver picks a ball from its workspace, then gives it as the taker takes it, together."""
    _add(doc, f"pick_{tag}", {giver: _window(rng, (3, 5), (1, 2))})
    give = _window(rng, (4, 6), (1, 2))
    take = [give[0] + rng.choice([-1, 0, 0, 1]), give[1] + rng.choice([0, 0, 1])]
    take[0] = min(max(take[0], 0.0), give[1] - 1)  # the two windows overlap: the hand-over can be simultaneous
    take[1] = max(take[1], take[0] + 1)
    _add(doc, f"give_{tag}", {giver: give})
    _add(doc, f"take_{tag}", {taker: take})
    _con(doc, f"pick_{tag}.end", f"give_{tag}.start")
    _con(doc, f"give_{tag}.start", f"take_{tag}.start", 0, 0)
    _con(doc, f"give_{tag}.end", f"take_{tag}.end", 0, 0)


def _private(doc: Doc, rng: random.Random, p: int, agents: list[str]) -> None:
    for i in range(1, p + 1):
        _add(doc, f"task{i}", {rng.choice(agents): _window(rng, (2, 5), (1, 2))})


def _to_deadline(doc: Doc) -> None:
    final = doc["events"][-1]
    for act in doc["activities"]:
        _con(doc, f"{act['id']}.end", final)


def paper(seed: int, k: int | None = None, handover: bool | None = None, private: int | None = None) -> Doc:
    """The paper's style: k balls either arm can remove, a hand-over, private tasks, a deadline."""
    rng = random.Random(f"paper-{seed}")
    k = rng.randint(2, 4) if k is None else k
    handover = rng.random() < 0.5 if handover is None else handover
    private = rng.randint(0, max(0, 6 - k - 3 * handover)) if private is None else private
    agents = ["left", "right"]
    doc = _doc(f"paper-k{k}-h{int(handover)}-p{private}-s{seed}", agents, ["e"])
    _balls(doc, rng, k, agents, (2, 2))
    if handover:
        giver = rng.choice(agents)
        _handover(doc, rng, "ball", giver, agents[1 - agents.index(giver)])
    _private(doc, rng, private, agents)
    _to_deadline(doc)
    return _finish(doc, rng, DELTA, (0.0, 0.2))


def milestones(seed: int, phases: int | None = None, per_phase: int | None = None) -> Doc:
    """Phases between milestones m1..mM; negative minimums between starts in a phase.

    A draw whose start windows no deadline can meet (two activities of one agent that fit
    neither order) is redrawn from the same seed's next stream.
    """
    for attempt in range(100):
        rng = random.Random(f"milestones-{seed}-{attempt}")
        doc = _milestones_draw(rng, seed, phases, per_phase)
        if min_deadline(doc, DELTA) is not None:
            return _finish(doc, rng, DELTA, (0.0, 0.2))
    raise ValueError(f"milestones seed {seed}: no feasible draw in 100 attempts")


def _milestones_draw(rng: random.Random, seed: int, phases: int | None, per_phase: int | None) -> Doc:
    phases = rng.randint(2, 3) if phases is None else phases
    per_phase = rng.randint(2, 3 if phases == 2 else 2) if per_phase is None else per_phase
    agents = ["left", "right"]
    names = [f"m{j}" for j in range(1, phases + 1)]
    doc = _doc(f"milestones-m{phases}-a{per_phase}-s{seed}", agents, names)
    for j, m in enumerate(names):
        ids = []
        for i in range(1, per_phase + 1):
            act_id = f"P{j + 1}_{i}"
            ids.append(act_id)
            first = _window(rng, (2, 6), (1, 3))
            options = {rng.choice(agents): first}
            if rng.random() < 0.8:
                other = next(a for a in agents if a not in options)
                lo = first[0] + rng.randint(-1, 3)
                options[other] = [max(1.0, lo), max(1.0, lo) + rng.randint(1, 3)]
            _add(doc, act_id, dict(sorted(options.items())))
            if j:
                _con(doc, names[j - 1], f"{act_id}.start")
            _con(doc, f"{act_id}.end", m)
        for x, y in itertools.pairwise(ids):
            # y may start up to `back` before x and at most `ahead` after it
            back, ahead = rng.randint(1, 3), rng.randint(1, 4)
            _con(doc, f"{x}.start", f"{y}.start", -float(back), float(ahead))
        if j:
            _con(doc, names[j - 1], m, 0, None)
    return doc


def three(seed: int, k: int | None = None, handover: bool | None = None) -> Doc:
    """Three agents: balls each doable by two or three of them, a hand-over, a deadline."""
    rng = random.Random(f"three-{seed}")
    k = rng.randint(3, 4) if k is None else k
    handover = rng.random() < 0.5 if handover is None else handover
    agents = ["left", "right", "third"]
    doc = _doc(f"three-k{k}-h{int(handover)}-s{seed}", agents, ["e"])
    _balls(doc, rng, k, agents, (2, 3))
    if handover:
        giver, taker = rng.sample(agents, 2)
        _handover(doc, rng, "ball", giver, taker)
    elif rng.random() < 0.5:
        _private(doc, rng, 1, agents)
    _to_deadline(doc)
    return _finish(doc, rng, DELTA, (0.0, 0.2))


def tight(seed: int) -> Doc:
    """The ``paper`` or ``milestones`` shape with 0-2% slack over a margin just above 40 ms."""
    rng = random.Random(f"tight-{seed}")
    if seed % 2 == 0:
        k = rng.randint(2, 3)
        handover = rng.random() < 0.5
        doc = paper(seed, k=k, handover=handover, private=rng.randint(0, 1))
    else:
        doc = milestones(seed, phases=2, per_phase=rng.randint(2, 3))
    doc["name"] = "tight-" + doc["name"].rsplit("-slack", 1)[0]
    return _finish(doc, rng, TIGHT_DELTA, (0.0, 0.02))


def concurrent(seed: int, pairs: int | None = None) -> Doc:
    """Pairs of activities run at once on different robots, their ends within a band, then a joint task.

    A draw no deadline can meet is redrawn from the same seed's next stream.
    """
    for attempt in range(100):
        rng = random.Random(f"concurrent-{seed}-{attempt}")
        doc = _concurrent_draw(rng, seed, pairs)
        if min_deadline(doc, DELTA) is not None:
            return _finish(doc, rng, DELTA, (0.0, 0.2))
    raise ValueError(f"concurrent seed {seed}: no feasible draw in 100 attempts")


def _concurrent_draw(rng: random.Random, seed: int, pairs: int | None) -> Doc:
    pairs = rng.randint(1, 2) if pairs is None else pairs
    agents = ["left", "right", "third"] if rng.random() < 0.3 else ["left", "right"]
    doc = _doc(f"concurrent-p{pairs}-a{len(agents)}-s{seed}", agents, ["e"])
    prev: str | None = None
    for i in range(1, pairs + 1):
        a, b, join = f"C{i}a", f"C{i}b", f"J{i}"
        first = rng.sample(agents, 2)  # two robots can run the pair at once
        for act, agent in zip((a, b), first, strict=True):
            options = {agent: _window(rng, (3, 7), (2, 5))}
            for other in agents:
                if other not in options and rng.random() < 0.5:
                    options[other] = _window(rng, (3, 8), (1, 4))
            _add(doc, act, dict(sorted(options.items(), key=lambda kv: agents.index(kv[0]))))
        _con(doc, f"{a}.start", f"{b}.start", -float(rng.randint(0, 2)), float(rng.randint(0, 3)))
        _add(doc, join, {rng.choice(agents): _window(rng, (1, 3), (1, 2))})
        band = float(rng.randint(1, 3))
        _con(doc, f"{a}.end", f"{join}.start", 0.0, band)
        _con(doc, f"{b}.end", f"{join}.start", 0.0, band)
        if prev is not None:
            _con(doc, f"{prev}.end", f"{a}.start")
            _con(doc, f"{prev}.end", f"{b}.start")
        prev = join
    if rng.random() < 0.4:
        _private(doc, rng, 1, agents)
    _to_deadline(doc)
    return doc


def structured(seed: int) -> Doc:
    """``chaski_core.bench.random_plan`` with 3-6 activities and 2-3 agents, as the old stress drew them."""
    return random_plan(3 + seed % 4, 2 + seed % 2, seed)


#: Generators by family name; each takes the seed and returns a chaski-plan/1 document.
FAMILIES: dict[str, Callable[[int], Doc]] = {
    "paper": paper,
    "milestones": milestones,
    "three": three,
    "tight": tight,
    "random": structured,
    "concurrent": concurrent,
}


def generate(family: str, seed: int) -> Doc:
    """The plan of ``family`` drawn with ``seed`` (a fresh document each call)."""
    try:
        gen = FAMILIES[family]
    except KeyError:
        raise ValueError(f"unknown plan family {family!r}; families: {', '.join(FAMILIES)}") from None
    return gen(seed)


def main(argv: list[str] | None = None) -> int:
    """``python -m chaski_core.families FAMILY SEED``: print that plan as YAML (for reproductions)."""
    import sys

    import yaml

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or not args[1].lstrip("-").isdigit():
        print(f"usage: python -m chaski_core.families FAMILY SEED  (families: {', '.join(FAMILIES)})", file=sys.stderr)
        return 2
    try:
        doc = generate(args[0], int(args[1]))
    except ValueError as exc:
        print(f"chaski_core.families: {exc}", file=sys.stderr)
        return 2
    print(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
