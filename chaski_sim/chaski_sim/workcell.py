"""The simulator's plain Python API: a plan's activities carried out as arm motions in the world.

``Workcell(plan)`` builds the world for the plan's two agents and checks that every activity has
a motion the world can do (errors name the place in the plan). ``start`` begins an activity on
an arm with a finish window, ``update_window`` follows a window update, ``step`` advances the
physics one step and returns the activities that ended in it. Times are world (simulated)
seconds. An arm does a motion no faster than the plan's shortest duration for it, times its
slow factor; it aims to finish at the earliest time its window and pace allow.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from chaski_core.errors import ChaskiError, PlanError, PlanIssue
from chaski_core.plan import Motion, Plan

from .motion import Act, HandOver, MotionRun, Move, Rendezvous, Segment
from .world import BALL_RADIUS, Layout, World

__all__ = ["Outcome", "Workcell", "check_motions"]

CARRY_Z = 0.22  # tool height for moves over the table
DROP_Z = 0.24  # tool height above a bin when letting go
MEET_SHARE = 0.6  # both hands reach the meeting point after this share of a hand-over's time
WINDOW_TOL = 1e-6
CATCH_UP = 0.6  # a goal that arrives late may be done in down to this share of the arm's pace


@dataclass(frozen=True)
class Outcome:
    """How an activity ended: when, whether inside its window, and why not."""

    agent: str
    activity: str
    finish: float
    success: bool
    message: str


def check_motions(plan: Plan, layout: Layout) -> None:
    """Every activity needs a motion, and each location it names must exist; raise PlanError if not."""
    issues: list[PlanIssue] = []
    missing = [a.id for a in plan.activities if a.id not in plan.motions]
    if missing:
        issues.append(PlanIssue("motions", f"the simulator needs a motion for every activity; none for {', '.join(missing)}"))
    for act_id, m in plan.motions.items():
        if m.kind == "remove_ball" and m.params["location"] not in layout.locations:
            known = ", ".join(str(k) for k in sorted(layout.locations))
            issues.append(
                PlanIssue(
                    f"motions.{act_id}.location", f"the workcell has no location {m.params['location']}; locations: {known}"
                )
            )
    if issues:
        raise PlanError(plan.source, issues)


class Workcell:
    """The world plus the motions running in it, one per arm at a time."""

    def __init__(self, plan: Plan, slow: Mapping[str, float] | None = None) -> None:
        self.plan = plan
        layout = Layout.for_agents(plan.agents)
        check_motions(plan, layout)
        self.slow = {a: 1.0 for a in plan.agents}
        for agent, factor in (slow or {}).items():
            if agent not in self.slow:
                raise ChaskiError(f"--slow {agent}={factor}: {agent!r} is not one of the plan's agents {list(plan.agents)}")
            if not (math.isfinite(factor) and factor > 0):
                raise ChaskiError(f"--slow {agent}={factor}: the factor must be a positive number")
            self.slow[agent] = float(factor)
        self.world = World(layout)
        self.runs: dict[str, tuple[str, MotionRun]] = {}
        self.handovers: dict[frozenset[str], HandOver] = {}
        self.done: dict[str, tuple[str, Outcome]] = {}  # activity -> (agent, outcome)
        self.plan_base = 0.0  # world time of plan time 0: messages give times in plan time

    @property
    def time(self) -> float:
        return self.world.time

    def out_of_reach(self) -> list[str]:
        """What the slow factors put past the plan: each option whose best time times its arm's factor
        exceeds the option's maximum, even before the settle interval the dispatchers keep from it."""
        out: list[str] = []
        for act in self.plan.activities:
            for agent, (lo, hi) in act.options.items():
                f = self.slow[agent]
                if f == 1 or f * lo <= hi:
                    continue
                need = f"{lo:g} s x {f:g} = {f * lo:g} s, over its {hi:g} s maximum"
                if len(act.options) == 1:
                    out.append(f"{act.id}: only {agent} can do it, in {need}: the plan cannot complete")
                else:
                    out.append(f"{act.id}: {agent} needs {need}: a run that gives it {agent} fails")
        return out

    def busy(self, agent: str) -> str | None:
        """The activity the arm is doing, if any."""
        run = self.runs.get(agent)
        return run[0] if run else None

    def start(self, agent: str, activity: str, lo: float, hi: float, commanded: float | None = None) -> MotionRun:
        """Begin ``activity`` on ``agent``'s arm now, to end inside [lo, hi] (world time).

        ``commanded`` is when the dispatcher started the activity: the arm's pace counts from
        then, and it hurries (down to CATCH_UP of its pace) to make up a goal delivered late."""
        if agent not in self.world.arms:
            raise ChaskiError(f"no arm named {agent!r}; arms: {', '.join(self.world.arms)}")
        try:
            act = self.plan.activity(activity)
        except KeyError:
            raise ChaskiError(f"the plan has no activity {activity!r}") from None
        if agent not in act.options:
            raise ChaskiError(f"{agent} has no option for {activity} (options: {', '.join(act.options)})")
        if agent in self.runs:
            raise ChaskiError(f"{agent} is busy with {self.runs[agent][0]}")
        if activity in self.done:
            raise ChaskiError(f"{activity} was already done by {self.done[activity][0]}")
        now = self.world.time
        origin = now if commanded is None else min(commanded, now)
        pace = self.slow[agent] * act.options[agent][0]
        target = min(max(origin + pace, lo), hi)
        segments = self._segments(agent, activity, self.plan.motions[activity])
        run = MotionRun(self.world, agent, segments, now, target, max(pace - (now - origin), CATCH_UP * pace), lo, hi)
        run.start = origin
        self.runs[agent] = (activity, run)
        return run

    def update_window(self, agent: str, activity: str, lo: float, hi: float) -> bool:
        """Follow a window update for the running activity; False if it is not running."""
        entry = self.runs.get(agent)
        if entry is None or entry[0] != activity:
            return False
        _, run = entry
        if abs(run.lo - lo) <= 1e-9 and abs(run.hi - hi) <= 1e-9:
            return True  # the window it runs to already (a goal sent again carries it too)
        pace_end = run.start + self.slow[agent] * self.plan.activity(activity).options[agent][0]
        run.retarget(min(max(pace_end, lo), hi), lo, hi)
        return True

    def cancel(self, agent: str) -> str | None:
        """Stop the arm's motion where it is (it holds its pose); returns the activity stopped."""
        entry = self.runs.pop(agent, None)
        if entry is None:
            return None
        self.world.command(agent, self.world.joint_positions(agent))
        return entry[0]

    def step(self) -> list[Outcome]:
        """One physics step; the activities that ended during it."""
        now = self.world.time
        for _, run in self.runs.values():
            run.step(now)
        self.world.step()
        ended: list[Outcome] = []
        for agent in list(self.runs):
            activity, run = self.runs[agent]
            if run.finish is None:
                continue
            del self.runs[agent]
            lo = run.lo
            inside = lo - WINDOW_TOL <= run.finish <= run.hi + WINDOW_TOL
            if run.errors:
                msg, ok = "; ".join(run.errors), False
            elif not inside:
                late = run.finish > run.hi
                off = f"{run.finish - run.hi:.3f} s after" if late else f"{lo - run.finish:.3f} s before"
                b = self.plan_base
                msg, ok = (
                    f"finished {off} its window [{lo - b:.3f}, {run.hi - b:.3f}] (plan time), outside it"
                    f" (slow x{self.slow[agent]:g})",
                    False,
                )
            else:
                msg, ok = "done", True
            out = Outcome(agent, activity, run.finish, ok, msg)
            self.done[activity] = (agent, out)
            ended.append(out)
        return ended

    def run_until_idle(self, limit: float = 120.0) -> list[Outcome]:
        """Step until no arm is moving (or ``limit`` seconds passed); every outcome in order."""
        out: list[Outcome] = []
        end = self.world.time + limit
        while self.runs and self.world.time < end:
            out += self.step()
        return out

    def world_check(self) -> dict[str, object]:
        """The world check: shared balls in the bin of the arm that removed them, striped balls handed over."""
        removed_by: dict[str, str] = {}
        for activity, (agent, _) in self.done.items():
            m = self.plan.motions[activity]
            if m.kind == "remove_ball":
                removed_by[f"ball{m.params['location']}"] = agent
        return self.world.world_check(removed_by)

    def close(self) -> None:
        self.world.close()

    # -- motions --------------------------------------------------------------------------------

    def _segments(self, agent: str, activity: str, m: Motion) -> list[Segment]:
        w = self.world
        a = w.layout.arms[agent]
        home = w.home_point(agent)
        here = w.tool_position(agent)
        if m.kind == "remove_ball":
            x, y = w.layout.locations[int(m.params["location"])]
            ball = f"ball{m.params['location']}"
            segs: list[Segment] = [
                Move((x, y, CARRY_Z), 0.0),
                Move((x, y, BALL_RADIUS), 0.0),
                Act(f"grasp {ball}", lambda: w.grasp(agent, ball)),
                Move((x, y, CARRY_Z), 0.0),
                Move(_drop(a.bin, ball), 0.0),
                Act("release", lambda: w.release(agent)),
                Move(home, 0.0),
            ]
            return _weigh(segs, here)
        if m.kind == "pick_striped":
            ball = f"striped_{agent}"
            sx, sy = a.striped
            tx, ty = a.stand
            segs = [
                Move((sx, sy, CARRY_Z), 0.0),
                Move((sx, sy, BALL_RADIUS), 0.0),
                Act(f"grasp {ball}", lambda: w.grasp(agent, ball)),
                Move((sx, sy, CARRY_Z), 0.0),
                Move((tx, ty, CARRY_Z), 0.0),
                Move((tx, ty, BALL_RADIUS + 0.004), 0.0),
                Act("release", lambda: w.release(agent)),
                Move((tx, ty, CARRY_Z), 0.0),
                Move(home, 0.0),
            ]
            return _weigh(segs, here)
        partner = str(m.params["partner"])
        giver, taker = (agent, self._performer(partner)) if m.kind == "give" else (self._performer(partner), agent)
        key = frozenset((activity, partner))
        handover = self.handovers.get(key)
        if handover is None or handover.done:
            handover = self.handovers[key] = HandOver(giver, taker)
        mx, my, mz = w.layout.meet
        toward = -a.side  # the hand points at the other arm
        near = (mx, my + 0.12 * a.side, mz)  # just short of the meeting point, on this arm's side
        if m.kind == "give":
            ball = f"striped_{agent}"
            tx, ty = a.stand
            before: list[Segment] = [
                Move((tx, ty, CARRY_Z), 0.0),
                Move((tx, ty, BALL_RADIUS), 0.0),
                Act(f"grasp {ball}", lambda: w.grasp(agent, ball)),
                Move((tx, ty, CARRY_Z), 0.0),
                Move(near, 0.0, down=False, toward_y=toward, cartesian=False),
                Move(w.layout.meet, 0.0, down=False, toward_y=toward),
            ]
            after: list[Segment] = [
                Move(near, 0.0, down=False, toward_y=toward),
                Move(home, 0.0, cartesian=False),
            ]
        else:
            before = [
                Move(near, 0.0, down=False, toward_y=toward, cartesian=False),
                Move(w.layout.meet, 0.0, down=False, toward_y=toward),
            ]
            after = [
                Move(near, 0.0, down=False, toward_y=toward),
                Move(_drop(a.bin, f"striped_{giver}"), 0.0, cartesian=False),
                Act("release", lambda: w.release(agent)),
                Move(home, 0.0),
            ]
        first = _weigh(before, here)
        second = _weigh(after, w.layout.meet)
        _scale(first, MEET_SHARE)
        _scale(second, 1.0 - MEET_SHARE)
        return [*first, Rendezvous(handover), *second]

    def _performer(self, activity: str) -> str:
        """Who does ``activity``: the agent running it, else its only option (hand-overs are fixed)."""
        for agent, (act, _) in self.runs.items():
            if act == activity:
                return agent
        options = list(self.plan.activity(activity).options)
        if len(options) != 1:
            raise ChaskiError(f"hand-over partner {activity} can be done by {', '.join(options)}: it must be fixed to one arm")
        return options[0]


_DROP_SPOT = {"ball1": (-0.06, -0.06), "ball2": (0.06, -0.06), "ball3": (-0.06, 0.06), "ball4": (0.06, 0.06)}


def _drop(bin_xy: tuple[float, float], ball: str) -> tuple[float, float, float]:
    """Where the tool lets ``ball`` go over a bin: a spot of its own, so balls do not land on each other."""
    dx, dy = _DROP_SPOT.get(ball, (0.0, 0.0))
    return (bin_xy[0] + dx, bin_xy[1] + dy, DROP_Z)


def _weigh(segs: list[Segment], start: tuple[float, float, float]) -> list[Segment]:
    """Give each move a weight by the distance its tool point travels (at least 3 cm)."""
    at = start
    for s in segs:
        if isinstance(s, Move):
            s.weight = max(0.03, math.dist(at, s.goal))
            at = s.goal
    return segs


def _scale(segs: list[Segment], share: float) -> None:
    total = sum(s.weight for s in segs)
    for s in segs:
        s.weight *= share / total
