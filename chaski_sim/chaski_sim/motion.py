"""Arm motions as timed segment lists, and their execution so a motion ends exactly when asked.

A motion is a list of segments: moves (the tool point to a goal, hand down or horizontal),
instantaneous acts (grasp, release) and at most one rendezvous (the hand-over). Each move has a
weight (its share of the motion's time). Every physics step the remaining weight is spread over
the time left until the target finish, capped by the arm's fastest pace, so the motion ends at
the target and follows any change of the target (a window update) from that step on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from .world import DT, World

__all__ = ["Move", "Act", "Rendezvous", "HandOver", "MotionRun", "smooth"]

Vec3 = tuple[float, float, float]
SUBPOINTS = 8  # IK points along a Cartesian move (joint angles are interpolated between them)


def smooth(u: float) -> float:
    """Minimum-jerk time scaling: 0 -> 0, 1 -> 1, zero velocity and acceleration at both ends."""
    u = min(max(u, 0.0), 1.0)
    return u * u * u * (10 - 15 * u + 6 * u * u)


@dataclass
class Move:
    """Bring the tool point to ``goal``: hand down, or horizontal pointing along ``toward_y``.

    ``cartesian`` moves go along a path in cylindrical coordinates about the arm's base
    (radius, angle and height change together); others interpolate the joint angles."""

    goal: Vec3
    weight: float
    down: bool = True
    toward_y: float = 0.0
    cartesian: bool = True
    path: list[list[float]] = field(default_factory=list)


@dataclass
class Act:
    """Something done at one instant (grasp, release); returns an error message or None."""

    name: str
    run: Callable[[], str | None]
    weight: float = 0.0


@dataclass
class HandOver:
    """The meeting of a give and a take: the grasp moves from the giver's hand to the taker's
    once both hands are at the meeting point."""

    giver: str
    taker: str
    arrived: set[str] = field(default_factory=set)
    done: bool = False
    error: str | None = None


@dataclass
class Rendezvous:
    """Wait at the meeting point until the partner is there, then hand the ball over."""

    handover: HandOver
    weight: float = 0.0


Segment = Move | Act | Rendezvous


def _cyl(world: World, arm: str, p: Vec3) -> tuple[float, float, float]:
    bx, by = world.layout.arms[arm].base
    return (math.hypot(p[0] - bx, p[1] - by), math.atan2(p[1] - by, p[0] - bx), p[2])


def _from_cyl(world: World, arm: str, r: float, phi: float, z: float) -> Vec3:
    bx, by = world.layout.arms[arm].base
    return (bx + r * math.cos(phi), by + r * math.sin(phi), z)


class MotionRun:
    """One motion of one arm, stepped with the world: it ends at ``target`` (or, if the arm is
    too slow for that, as soon as its pace allows) and reports progress and errors."""

    def __init__(
        self, world: World, arm: str, segments: Sequence[Segment], now: float, target: float, pace: float, lo: float, hi: float
    ) -> None:
        self.world, self.arm = world, arm
        self.segments = list(segments)
        self.total = sum(s.weight for s in self.segments)
        self.start = now
        self.target = target
        self.lo, self.hi = lo, hi
        self.max_rate = self.total / max(pace, 1e-9)  # weight per second at the arm's fastest pace
        self.index = 0
        self.u = 0.0
        self.done_weight = 0.0
        self.errors: list[str] = []
        self.finish: float | None = None
        self.q = list(world.arms[arm].targets)
        self._point = world.tool_position(arm)
        self._down, self._toward = True, 0.0

    @property
    def finished(self) -> bool:
        return self.finish is not None

    @property
    def progress(self) -> float:
        return 1.0 if self.finished else min(1.0, self.done_weight / self.total) if self.total > 0 else 0.0

    def expected_finish(self, now: float) -> float:
        """When it will end at its pace: the target, or later if the arm cannot make the target."""
        if self.finish is not None:
            return self.finish
        return max(self.target, now + (self.total - self.done_weight) / self.max_rate)

    def retarget(self, target: float, lo: float, hi: float) -> None:
        """A new finish target (a window update): the rest of the motion is re-timed from the next step."""
        self.target, self.lo, self.hi = target, lo, hi

    def step(self, now: float) -> None:
        """Advance the motion over the physics step [now, now + DT] and command the arm."""
        if self.finish is not None:
            return
        remaining = self.total - self.done_weight
        left = self.target - now
        rate = self.max_rate if left <= 1e-12 else min(self.max_rate, remaining / left)
        budget = DT
        while budget > 1e-12 and self.index < len(self.segments):
            seg = self.segments[self.index]
            if isinstance(seg, Act):
                err = seg.run()
                if err and not self.errors:
                    self.errors.append(err)
                self._next()
                continue
            if isinstance(seg, Rendezvous):
                if not self._meet(seg, now + DT - budget):
                    break  # waiting: the time passes, the weight stays
                self._next()
                continue
            if not seg.path:
                self._plan(seg)
            need = (1.0 - self.u) * seg.weight / rate if rate > 0 else math.inf
            if need <= budget:
                budget -= need
                self.done_weight += (1.0 - self.u) * seg.weight
                self.u = 1.0
                self._pose(seg)
                self._next()
            else:
                du = budget * rate / seg.weight
                self.u += du
                self.done_weight += du * seg.weight
                budget = 0.0
                self._pose(seg)
        self.world.command(self.arm, self.q)
        if self.index >= len(self.segments):
            self.finish = now + DT - budget

    def _next(self) -> None:
        self.index += 1
        self.u = 0.0

    def _plan(self, seg: Move) -> None:
        """The joint path of a move, solved once when it begins (cheap: a few IK calls per move)."""
        w, arm = self.world, self.arm
        start = self._point
        if seg.cartesian:
            r0, f0, z0 = _cyl(w, arm, start)
            r1, f1, z1 = _cyl(w, arm, seg.goal)
            df = math.atan2(math.sin(f1 - f0), math.cos(f1 - f0))
            points = [
                _from_cyl(w, arm, r0 + (r1 - r0) * k / SUBPOINTS, f0 + df * k / SUBPOINTS, z0 + (z1 - z0) * k / SUBPOINTS)
                for k in range(1, SUBPOINTS + 1)
            ]
        else:
            points = [seg.goal]
        path = [list(self.q)]
        for pt in points:
            # into the horizontal hand-over posture: solve from the standard pose, not from a hand pointing down
            seed = w.handover_seed(arm) if not seg.down and not seg.cartesian else path[-1]
            path.append(w.solve_ik(arm, pt, seg.down, seg.toward_y, seed=seed))
        seg.path = path
        self._point = seg.goal

    def _pose(self, seg: Move) -> None:
        s = smooth(self.u) * (len(seg.path) - 1)
        i = min(int(s), len(seg.path) - 2)
        f = s - i
        a, b = seg.path[i], seg.path[i + 1]
        self.q = [x + (y - x) * f for x, y in zip(a, b, strict=True)]

    def _meet(self, seg: Rendezvous, now: float) -> bool:
        h = seg.handover
        if h.done:
            if h.error and not self.errors:
                self.errors.append(h.error)
            return True
        h.arrived.add(self.arm)
        if {h.giver, h.taker} <= h.arrived:
            h.error = self.world.transfer(h.giver, h.taker)
            h.done = True
            if h.error and not self.errors:
                self.errors.append(h.error)
            return True
        if now > self.hi:
            partner = h.taker if self.arm == h.giver else h.giver
            self.errors.append(f"hand-over: {partner} was not at the meeting point by the window's end {self.hi:.3f}")
            h.done, h.error = True, self.errors[-1]
            return True
        return False
