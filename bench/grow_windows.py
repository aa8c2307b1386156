"""What a dispatcher that grows its drawn table gives back, measured on the dispatcher itself.

    nice .venv/bin/python bench/grow_windows.py                       # two-arm and six balls
    nice .venv/bin/python bench/grow_windows.py --plan plans/barrett_two_arm.yaml --extra 50 --seeds 1 2 --witnesses on

Each run is ``chaski simulate PLAN --candidates N --grow M`` (in-process, ``chaski_core.sim``), with
the window witnesses (``Growth.witnesses``) and without (the default), side by side. At
every switch onto a grown table (``chaski_core.dispatch.grow``), for every event not yet executed,
three windows: the exact hull after the history then (``chaski_core.hull``: the earliest and
latest time the event can take in some feasible component that agrees with it, no enumeration),
the hull of the old dispatcher's live candidates (each one's network with the history pinned,
as ``bench/hull_windows.py`` computes the drawn hull: what it can offer at most) and the hull of
its successor's live candidates on the grown table. It prints how many of the
windows equal the exact one and the seconds lost at the late end (where deadlines are), before and
after each switch; the slowest dispatcher call (every call after ``start``, the steps of the
switches among them); and the successors' builds (wall time, between the calls: a node would run
them beside its executor).
The hull counts components the dispatchers have dropped as overdue (a deadline already past), so
the exact windows are, if anything, wider than what any dispatcher could offer.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "chaski_core"))

from hull_windows import drawn_hull  # noqa: E402

from chaski_core.baseline import component_apsp  # noqa: E402
from chaski_core.diagram import decision_diagram  # noqa: E402
from chaski_core.dispatch import CandidateTable, Dispatcher  # noqa: E402
from chaski_core.dispatch.grow import GrowingDispatcher, Growth  # noqa: E402
from chaski_core.hull import HullQuery  # noqa: E402
from chaski_core.plan import load_plan  # noqa: E402
from chaski_core.sample import sampled_components  # noqa: E402
from chaski_core.sim import SimConfig, simulate  # noqa: E402

PLANS = ["plans/barrett_two_arm.yaml", "plans/barrett_two_arm_6balls.yaml"]


def offered(d: Dispatcher) -> dict[int, tuple[float, float]]:
    """Per event not yet executed: its earliest and latest time over ``d``'s live candidates, each
    one's network with the history pinned (``hull_windows.drawn_hull``)."""
    t = d.state.table
    plan = t.plan
    mats, agents = [], []
    for k in np.flatnonzero(d.state.alive).tolist():
        who = t.assignments[int(t.cand_assign[k])]
        apsp = component_apsp(plan, who, t.orders[k])
        assert apsp is not None
        mats.append(apsp)
        agents.append(dict(who))
    got = drawn_hull(plan, np.stack(mats), agents, d.state.history())
    assert got is not None, "the live candidates agree with the history"
    return {x: (float(got[0][x]), float(got[1][x])) for x in np.flatnonzero(~d.state.executed).tolist()}


class Tally:
    def __init__(self) -> None:
        self.pairs = self.equal = 0
        self.lost: list[float] = []

    def add(self, exact: tuple[float, float], got: tuple[float, float]) -> None:
        self.pairs += 1
        lo, hi = exact
        self.equal += abs(lo - got[0]) < 1e-3 and (hi == got[1] or abs(hi - got[1]) < 1e-3)
        if np.isfinite(hi):
            self.lost.append(max(0.0, hi - got[1]))

    def line(self) -> str:
        if not self.pairs:
            return "no windows"
        lost = self.lost or [0.0]
        return (
            f"{self.equal} of {self.pairs} windows exact ({100 * self.equal / self.pairs:.1f}%); seconds lost at the late end: "
            f"median {statistics.median(lost):.2f}, p90 {np.percentile(lost, 90):.2f}, max {max(lost):.2f}"
        )


def run(path: str, size: int, extra: int, seeds: list[int], witnesses: bool = True) -> list[str]:
    plan = load_plan(ROOT / path)
    dg = decision_diagram(plan)
    comps = sampled_components(dg, size)
    table = CandidateTable.from_components(comps)
    before, after = Tally(), Tally()
    builds: list[float] = []
    switches = abandoned = nothing = 0
    walls = []
    seen: list[tuple[dict[str, tuple[float, str]], dict[int, tuple[float, float]], dict[int, tuple[float, float]]]] = []
    enter = GrowingDispatcher._enter

    measuring = [0.0]  # seconds the measurement itself took inside the call (left out of its time)

    def spy(self: GrowingDispatcher, succ: Any, old: Any, point: float, switch: float) -> bool:
        ok = enter(self, succ, old, point, switch)
        if ok and self.current.config.agent == plan.agents[0]:
            t0 = time.perf_counter()
            seen.append((succ.state.history(), offered(old), offered(succ)))
            measuring[0] += time.perf_counter() - t0
        return ok

    calls: list[tuple[float, bool]] = []  # every call of the agents' dispatchers: (seconds, a step of a switch)
    call = GrowingDispatcher._call

    def timed(self: GrowingDispatcher, now: float, given: Any) -> Any:
        step = self._phase is not None or (self.due is not None and now >= self.due.switch)
        t0, m0 = time.perf_counter(), measuring[0]
        out = call(self, now, given)
        calls.append((time.perf_counter() - t0 - (measuring[0] - m0), step))
        return out

    GrowingDispatcher._enter = spy  # type: ignore[method-assign]
    GrowingDispatcher._call = timed  # type: ignore[method-assign]
    try:
        for seed in seeds:
            t0 = time.perf_counter()
            res = simulate(table, SimConfig(seed=seed, grow=Growth(extra, 0.5, seed=seed, witnesses=witnesses)), comps)
            walls.append(time.perf_counter() - t0)
            if not (res.completed and res.agents_agree):
                return [f"{plan.name}: seed {seed} did not complete ({res.reason})"]
            for g in res.growth.values():
                builds += g.build_seconds
                switches += g.switches
                abandoned += g.abandoned
                nothing += g.nothing_new
    finally:
        GrowingDispatcher._enter = enter  # type: ignore[method-assign]
        GrowingDispatcher._call = call  # type: ignore[method-assign]
    for hist, old, new in seen:
        q = HullQuery(plan, hist)
        for x in old:
            e = plan.events[x]
            exact = (q.earliest(e), q.latest(e))
            before.add(exact, old[x])
            after.add(exact, new[x])
    ms = sorted(1e3 * b for b in builds)
    return [
        f"{plan.name}: {dg.components_feasible} components, N = {size} drawn, {extra} drawn anew at each growth point"
        f"{' and the window witnesses' if witnesses else ' (draws only)'}, seeds {seeds}",
        f"  switches {switches} over the agents ({abandoned} abandoned, {nothing} growth points with nothing new); "
        f"simulated run {statistics.median(walls):.1f} s of wall time (median)",
        f"  before each switch (the drawn table as pruned): {before.line()}",
        f"  after it (the grown table):                     {after.line()}",
        f"  dispatcher calls after start(), {len(calls)}: max {1e3 * max(c for c, _ in calls):.1f} ms; the switches' steps,"
        f" {sum(1 for _, w in calls if w)}: max {1e3 * max((c for c, w in calls if w), default=0.0):.1f} ms; "
        f"builds {len(ms)}: median {statistics.median(ms):.1f} ms, max {ms[-1]:.1f} ms (wall, between calls; shared by the"
        " agents of a process)",
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plan", action="append", help="plan file(s), relative to the repository (default: two-arm, six balls)")
    ap.add_argument("--size", type=int, default=500, help="components drawn at the start (default 500)")
    ap.add_argument("--extra", type=int, nargs="+", default=[50, 200], help="drawn anew at each growth point (default 50 200)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument(
        "--witnesses",
        choices=["both", "on", "off"],
        default="both",
        help="grow with each pending event's window witnesses (Growth.witnesses), without, or both side by side (default)",
    )
    args = ap.parse_args(argv)
    modes = {"both": [False, True], "on": [True], "off": [False]}[args.witnesses]
    for path in args.plan or PLANS:
        for extra in args.extra:
            for witnesses in modes:
                for line in run(path, args.size, extra, args.seeds, witnesses):
                    print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
