"""The multi-agent plan model (chaski-plan/1) and its loader.

The loader applies the spec's defaults and checks every rule before anything runs; all
problems found are reported together, each with its place in the file
(``activities[2].options.left``), what is wrong and what is allowed.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import PlanError, PlanIssue

__all__ = [
    "FORMAT",
    "Activity",
    "Constraint",
    "MOTION_KINDS",
    "Motion",
    "Plan",
    "load_plan",
    "parse_plan",
    "plan_to_dict",
]

FORMAT = "chaski-plan/1"
AGENT_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_TOP_KEYS = {"format", "name", "agents", "epoch", "events", "activities", "constraints", "motions"}
# The optional ``motions`` section: each motion kind and the parameters it takes (all required).
MOTION_KINDS: Mapping[str, tuple[str, ...]] = {
    "remove_ball": ("location",),
    "pick_striped": (),
    "give": ("partner",),
    "take": ("partner",),
}
_HANDOVER_PAIR = {"give": "take", "take": "give"}
_ACTIVITY_KEYS = {"id", "start", "end", "options"}
_CONSTRAINT_KEYS = {"from", "to", "min", "max"}


@dataclass(frozen=True)
class Activity:
    """An activity: its start and end events and, per agent able to do it, [min, max] duration."""

    id: str
    start: str
    end: str
    options: Mapping[str, tuple[float, float]]

    @property
    def hull(self) -> tuple[float, float]:
        """The relaxation of the disjunctive duration: the union's lower and upper bound."""
        return (min(lo for lo, _ in self.options.values()), max(hi for _, hi in self.options.values()))


@dataclass(frozen=True)
class Constraint:
    """``lo <= t(target) - t(source) <= hi``; ``index`` is its position in the file."""

    source: str
    target: str
    lo: float
    hi: float
    index: int

    def describe(self) -> str:
        lo = "-inf" if self.lo == -math.inf else f"{self.lo:g}"
        hi = "inf" if self.hi == math.inf else f"{self.hi:g}"
        return f"constraints[{self.index}]: {lo} <= {self.target} - {self.source} <= {hi}"


@dataclass(frozen=True)
class Motion:
    """What a robot does for an activity (the optional ``motions`` section): a kind and its parameters."""

    kind: str
    params: Mapping[str, int | str]


@dataclass(frozen=True)
class Plan:
    """A validated chaski-plan/1 plan with defaults applied."""

    name: str
    agents: tuple[str, ...]
    epoch: str
    milestones: tuple[str, ...]
    activities: tuple[Activity, ...]
    constraints: tuple[Constraint, ...]
    source: str = "<plan>"
    motions: Mapping[str, Motion] = field(default_factory=dict)
    events: tuple[str, ...] = field(init=False)
    index: Mapping[str, int] = field(init=False, repr=False)
    owner: Mapping[str, str | None] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        events = [self.epoch, *self.milestones]
        owner: dict[str, str | None] = {e: None for e in events}
        for act in self.activities:
            events += [act.start, act.end]
            owner[act.start] = act.id
            owner[act.end] = act.id
        object.__setattr__(self, "events", tuple(events))
        object.__setattr__(self, "index", {e: i for i, e in enumerate(events)})
        object.__setattr__(self, "owner", owner)

    def activity(self, activity_id: str) -> Activity:
        for act in self.activities:
            if act.id == activity_id:
                return act
        raise KeyError(activity_id)

    @property
    def free_events(self) -> tuple[str, ...]:
        """Events that belong to no activity (the epoch and milestones): any agent may execute them."""
        return (self.epoch, *self.milestones)

    def assignment_count(self) -> int:
        """Number of full task assignments (one option per activity)."""
        return math.prod(len(a.options) for a in self.activities)


def load_plan(path: str | Path) -> Plan:
    """Read a chaski-plan/1 file (YAML or JSON); raise PlanError naming every problem."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanError(source, [PlanIssue("", f"cannot read the file: {exc.strerror or exc}")]) from None
    except UnicodeDecodeError:
        raise PlanError(source, [PlanIssue("", "the file is not UTF-8 text")]) from None
    try:
        data = json.loads(text) if source.endswith(".json") else yaml.safe_load(text)
    except (yaml.YAMLError, json.JSONDecodeError) as exc:
        detail = str(exc).replace("\n", " ")
        raise PlanError(source, [PlanIssue("", f"not valid YAML or JSON: {detail}")]) from None
    return parse_plan(data, source)


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check_keys(obj: Mapping[str, Any], allowed: set[str], place: str, issues: list[PlanIssue]) -> None:
    for key in obj:
        if key not in allowed:
            where = f"{place}.{key}" if place else str(key)
            issues.append(PlanIssue(where, f"unknown key; allowed: {', '.join(sorted(allowed))}"))


def _name(obj: object, place: str, what: str, issues: list[PlanIssue]) -> str | None:
    if isinstance(obj, str) and obj.strip():
        return obj
    issues.append(PlanIssue(place, f"{what} must be a non-empty string, got {obj!r}"))
    return None


def _bound(value: object, place: str, default: float, null: float, issues: list[PlanIssue]) -> float | None:
    if value is None:
        return null
    if not _is_number(value):
        issues.append(PlanIssue(place, f"must be a number, .inf or null, got {value!r}"))
        return None
    v = float(value)  # type: ignore[arg-type]
    if math.isnan(v):
        issues.append(PlanIssue(place, "must be a number, not NaN"))
        return None
    return v


def parse_plan(data: object, source: str = "<plan>") -> Plan:
    """Validate a parsed plan document and apply the spec's defaults."""
    issues: list[PlanIssue] = []
    if not isinstance(data, Mapping):
        raise PlanError(source, [PlanIssue("", f"a plan must be a mapping at top level, got {type(data).__name__}")])
    _check_keys(data, _TOP_KEYS, "", issues)
    fmt = data.get("format")
    if fmt is None:
        issues.append(PlanIssue("format", f"missing; must be exactly {FORMAT!r}"))
    elif fmt != FORMAT:
        issues.append(PlanIssue("format", f"unknown format {fmt!r}; must be exactly {FORMAT!r}"))
    name = data.get("name")
    if name is None:
        issues.append(PlanIssue("name", "missing; a plan needs a name (free text)"))
        name = ""
    elif not isinstance(name, str):
        issues.append(PlanIssue("name", f"must be a string, got {name!r}"))
        name = str(name)

    agents: list[str] = []
    raw_agents = data.get("agents")
    if raw_agents is None:
        issues.append(PlanIssue("agents", "missing; list the agents, e.g. [left, right]"))
    elif not isinstance(raw_agents, list) or not raw_agents:
        issues.append(PlanIssue("agents", "must be a non-empty list of agent names"))
    else:
        for i, agent in enumerate(raw_agents):
            if not isinstance(agent, str) or not AGENT_NAME.match(agent):
                issues.append(PlanIssue(f"agents[{i}]", f"bad agent name {agent!r}; allowed: [a-z][a-z0-9_]*"))
            elif agent in agents:
                issues.append(PlanIssue(f"agents[{i}]", f"duplicate agent {agent!r}"))
            else:
                agents.append(agent)

    epoch = data.get("epoch", "s")
    epoch = _name(epoch, "epoch", "the epoch", issues) or "s"
    declared: dict[str, str] = {epoch: "epoch"}

    def declare(event: str, place: str) -> None:
        if event in declared:
            issues.append(PlanIssue(place, f"duplicate event name {event!r} (already {declared[event]})"))
        else:
            declared[event] = place

    milestones: list[str] = []
    raw_events = data.get("events", [])
    if raw_events is None:
        raw_events = []
    if not isinstance(raw_events, list):
        issues.append(PlanIssue("events", "must be a list of event names"))
        raw_events = []
    for i, ev in enumerate(raw_events):
        ev_name = _name(ev, f"events[{i}]", "an event name", issues)
        if ev_name is None:
            continue
        if ev_name == epoch:
            continue  # listing the epoch among the events is harmless (the shipped plans do)
        declare(ev_name, f"events[{i}]")
        milestones.append(ev_name)

    activities: list[Activity] = []
    raw_acts = data.get("activities")
    ids: set[str] = set()
    if raw_acts is None:
        issues.append(PlanIssue("activities", "missing; a plan needs a list of activities"))
        raw_acts = []
    elif not isinstance(raw_acts, list):
        issues.append(PlanIssue("activities", "must be a list of activities"))
        raw_acts = []
    for i, act in enumerate(raw_acts):
        place = f"activities[{i}]"
        if not isinstance(act, Mapping):
            issues.append(PlanIssue(place, "must be a mapping with id and options"))
            continue
        _check_keys(act, _ACTIVITY_KEYS, place, issues)
        act_id = _name(act.get("id"), f"{place}.id", "an activity id", issues)
        if act_id is None:
            continue
        if act_id in ids:
            issues.append(PlanIssue(f"{place}.id", f"duplicate activity id {act_id!r}"))
            continue
        ids.add(act_id)
        start = _name(act.get("start", f"{act_id}.start"), f"{place}.start", "a start event", issues)
        end = _name(act.get("end", f"{act_id}.end"), f"{place}.end", "an end event", issues)
        if start is None or end is None:
            continue
        if start == end:
            issues.append(PlanIssue(f"{place}.end", f"start and end must be different events, both are {start!r}"))
            continue
        declare(start, f"{place}.start")
        declare(end, f"{place}.end")
        options = _parse_options(act.get("options"), f"{place}.options", agents, raw_agents, issues)
        if options is not None:
            activities.append(Activity(act_id, start, end, options))

    constraints: list[Constraint] = []
    raw_cons = data.get("constraints", [])
    if raw_cons is None:
        raw_cons = []
    if not isinstance(raw_cons, list):
        issues.append(PlanIssue("constraints", "must be a list of {from, to, min, max}"))
        raw_cons = []
    for i, con in enumerate(raw_cons):
        place = f"constraints[{i}]"
        if not isinstance(con, Mapping):
            issues.append(PlanIssue(place, "must be a mapping {from, to, min, max}"))
            continue
        _check_keys(con, _CONSTRAINT_KEYS, place, issues)
        ends: list[str] = []
        for key in ("from", "to"):
            ev = con.get(key)
            if ev is None:
                issues.append(PlanIssue(f"{place}.{key}", "missing; name a declared event"))
            elif not isinstance(ev, str) or ev not in declared:
                known = ", ".join(sorted(declared)) if len(declared) <= 12 else f"{len(declared)} declared events"
                issues.append(PlanIssue(f"{place}.{key}", f"undeclared event {ev!r}; declared: {known}"))
            else:
                ends.append(ev)
        lo = _bound(con.get("min", 0), f"{place}.min", 0.0, -math.inf, issues)
        hi = _bound(con.get("max", math.inf), f"{place}.max", math.inf, math.inf, issues)
        if lo is not None and lo == math.inf:
            issues.append(PlanIssue(f"{place}.min", "min cannot be +inf"))
            continue
        if hi is not None and hi == -math.inf:
            issues.append(PlanIssue(f"{place}.max", "max cannot be -inf"))
            continue
        if lo is not None and hi is not None and lo > hi:
            issues.append(PlanIssue(place, f"min {lo:g} > max {hi:g}; need min <= max"))
            continue
        if len(ends) == 2 and ends[0] == ends[1]:
            issues.append(PlanIssue(place, f"from and to are the same event {ends[0]!r}; a constraint relates two events"))
            continue
        if len(ends) == 2 and lo is not None and hi is not None:
            constraints.append(Constraint(ends[0], ends[1], lo, hi, i))

    motions = _parse_motions(data.get("motions"), {a.id: a for a in activities}, issues)

    if issues:
        raise PlanError(source, issues)
    return Plan(str(name), tuple(agents), epoch, tuple(milestones), tuple(activities), tuple(constraints), source, motions)


def _parse_motions(raw: object, acts: Mapping[str, Activity], issues: list[PlanIssue]) -> dict[str, Motion]:
    """The ``motions`` section: activity id -> {motion: KIND, PARAM: VALUE...}, checked against MOTION_KINDS."""
    if raw is None:
        return {}
    example = "e.g. {loc1: {motion: remove_ball, location: 1}}"
    if not isinstance(raw, Mapping):
        issues.append(PlanIssue("motions", f"must map activity ids to motions, {example}"))
        return {}
    motions: dict[str, Motion] = {}
    kinds = ", ".join(sorted(MOTION_KINDS))
    for act_id, spec in raw.items():
        place = f"motions.{act_id}"
        if act_id not in acts:
            known = ", ".join(sorted(acts)) if len(acts) <= 12 else f"{len(acts)} activities"
            issues.append(PlanIssue(place, f"no activity {act_id!r} in the plan; activities: {known}"))
            continue
        if not isinstance(spec, Mapping):
            issues.append(PlanIssue(place, f"must be a mapping {{motion: KIND, ...}}, {example}"))
            continue
        kind = spec.get("motion")
        if not isinstance(kind, str) or kind not in MOTION_KINDS:
            what = "missing" if kind is None else f"unknown motion {kind!r}"
            issues.append(PlanIssue(f"{place}.motion", f"{what}; motions: {kinds}"))
            continue
        takes = MOTION_KINDS[kind]
        params: dict[str, int | str] = {}
        ok = True
        for key, value in spec.items():
            if key == "motion":
                continue
            if key not in takes:
                allowed = ", ".join(takes) if takes else "no parameters"
                issues.append(PlanIssue(f"{place}.{key}", f"unknown parameter of {kind}; it takes {allowed}"))
                ok = False
            elif key == "location" and (not isinstance(value, int) or isinstance(value, bool) or value < 1):
                issues.append(PlanIssue(f"{place}.location", f"must be a location number 1, 2, ..., got {value!r}"))
                ok = False
            elif key == "partner" and (not isinstance(value, str) or value not in acts):
                issues.append(PlanIssue(f"{place}.partner", f"must name an activity of the plan, got {value!r}"))
                ok = False
            else:
                params[str(key)] = value
        for key in takes:
            if key not in spec:
                issues.append(PlanIssue(place, f"{kind} needs {key}"))
                ok = False
        if ok:
            motions[str(act_id)] = Motion(kind, params)
    _check_motion_links(motions, acts, issues)
    return motions


def _check_motion_links(motions: Mapping[str, Motion], acts: Mapping[str, Activity], issues: list[PlanIssue]) -> None:
    """One ball per location; a give and a take name each other and are done by different agents."""
    where: dict[object, str] = {}
    for act_id, m in motions.items():
        if m.kind == "remove_ball":
            loc = m.params["location"]
            if loc in where:
                issues.append(PlanIssue(f"motions.{act_id}.location", f"location {loc} is already emptied by {where[loc]}"))
            else:
                where[loc] = act_id
        elif m.kind in _HANDOVER_PAIR:
            partner = str(m.params["partner"])
            other = motions.get(partner)
            want = _HANDOVER_PAIR[m.kind]
            if other is None or other.kind != want:
                issues.append(
                    PlanIssue(f"motions.{act_id}.partner", f"{partner} must have motion {want} (the other side of the hand-over)")
                )
            elif other.params.get("partner") != act_id:
                issues.append(
                    PlanIssue(
                        f"motions.{act_id}.partner",
                        f"{partner} names {other.params.get('partner')!r} as its partner, not {act_id!r}",
                    )
                )
            elif set(acts[act_id].options) & set(acts[partner].options):
                both = ", ".join(sorted(set(acts[act_id].options) & set(acts[partner].options)))
                issues.append(
                    PlanIssue(
                        f"motions.{act_id}.partner",
                        f"a hand-over needs two agents, but {both} may do both {act_id} and {partner}",
                    )
                )


def _parse_options(
    raw: object, place: str, agents: Sequence[str], raw_agents: object, issues: list[PlanIssue]
) -> dict[str, tuple[float, float]] | None:
    if not isinstance(raw, Mapping) or not raw:
        issues.append(PlanIssue(place, "must map at least one agent to [min, max], e.g. {left: [8, 10]}"))
        return None
    options: dict[str, tuple[float, float]] = {}
    ok = True
    for agent, bounds in raw.items():
        where = f"{place}.{agent}"
        if agent not in agents:
            if isinstance(raw_agents, list) and agent in raw_agents:
                ok = False  # already reported as a bad agent name
                continue
            issues.append(PlanIssue(where, f"agent {agent!r} is not in the plan's agents {list(agents)}"))
            ok = False
            continue
        if not isinstance(bounds, list) or len(bounds) != 2 or not all(_is_number(b) for b in bounds):
            issues.append(PlanIssue(where, f"must be [min, max] with two numbers, got {bounds!r}"))
            ok = False
            continue
        lo, hi = float(bounds[0]), float(bounds[1])
        if math.isnan(lo) or math.isnan(hi) or math.isinf(lo) or math.isinf(hi):
            issues.append(PlanIssue(where, f"durations must be finite, got [{lo:g}, {hi:g}]; need 0 <= min <= max < inf"))
            ok = False
        elif lo < 0:
            issues.append(PlanIssue(where, f"negative duration min {lo:g}; need 0 <= min <= max < inf"))
            ok = False
        elif lo > hi:
            issues.append(PlanIssue(where, f"min {lo:g} > max {hi:g}; need 0 <= min <= max < inf"))
            ok = False
        else:
            options[str(agent)] = (lo, hi)
    return options if ok else None


def _bound_out(x: float) -> float | None:
    return None if math.isinf(x) else x


def plan_to_dict(plan: Plan) -> dict[str, Any]:
    """The plan as a chaski-plan/1 document with every default written out (JSON-safe).

    ``motions`` appears only when the plan has it, so plans without one keep their content hash."""
    doc: dict[str, Any] = {
        "format": FORMAT,
        "name": plan.name,
        "agents": list(plan.agents),
        "epoch": plan.epoch,
        "events": list(plan.milestones),
        "activities": [
            {"id": a.id, "start": a.start, "end": a.end, "options": {k: [lo, hi] for k, (lo, hi) in a.options.items()}}
            for a in plan.activities
        ],
        "constraints": [
            {"from": c.source, "to": c.target, "min": _bound_out(c.lo), "max": _bound_out(c.hi)} for c in plan.constraints
        ],
    }
    if plan.motions:
        doc["motions"] = {k: {"motion": m.kind, **m.params} for k, m in plan.motions.items()}
    return doc
