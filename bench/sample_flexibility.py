"""What a drawn candidate set gives up: the share of the plan's schedules its dispatcher still accepts.

    nice .venv/bin/python bench/sample_flexibility.py                       # two-arm, 200 schedules
    nice .venv/bin/python bench/sample_flexibility.py --plan plans/barrett_two_arm_6balls.yaml --sizes 500 2000

``chaski simulate --candidates N`` dispatches on N components drawn from the decision diagram
(``chaski_core.sample``): sound and free of dead ends, but schedules that only dropped components
allow are refused. This measures how many. Schedules are drawn from the plan itself, not from a
dispatcher: a component uniformly among all the diagram's paths (``Diagram.path``), then a time
for each event in a random order, uniform in its window given the times already drawn (the
component's APSP is decomposable, so every such draw is a schedule of it). Each schedule is
checked against the plan's semantics (``check_trace``) and replayed (``chaski_core.trace.replay``)
on the dispatch table of every candidate set asked for: a schedule is accepted when the
dispatcher allows each of its executions. With the whole set (where it can be enumerated) every
schedule must be accepted: that is the dispatcher's maximal flexibility, checked here too.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def draw_schedule(dg: object, rng: random.Random) -> tuple[dict[str, tuple[float, str]], dict[str, str]]:
    """A schedule of a uniformly drawn component: (event -> (time, agent), activity -> agent)."""
    from chaski_core.diagram import Diagram

    assert isinstance(dg, Diagram)
    arcs = dg.path(rng.randrange(dg.components_feasible))
    agents, _ = dg.decode(arcs)
    d = dg.apsp(arcs)
    plan = dg.plan
    n = len(plan.events)
    lb, ub = -d[:, plan.index[plan.epoch]].copy(), d[plan.index[plan.epoch], :].copy()
    order = list(range(n))
    rng.shuffle(order)
    times = np.full(n, np.nan)
    for x in order:
        # a millisecond grid inside the window (ends included), so no draw sits a rounding error outside it
        lo, hi = np.ceil(lb[x] * 1000 - 1e-6) / 1000, np.floor(ub[x] * 1000 + 1e-6) / 1000
        # a window narrower than the grid's step (a rigid one): its lower end
        t = float(lb[x]) if hi < lo else float(lo) + rng.randrange(round(float(hi - lo) * 1000) + 1) / 1000
        times[x] = t
        ub = np.minimum(ub, t + d[x, :])
        lb = np.maximum(lb, t - d[:, x])
    doer = {}
    for act in plan.activities:
        doer[act.start] = doer[act.end] = agents[act.id]
    first = plan.agents[0]
    events = {e: (float(times[i]), doer.get(e, first)) for i, e in enumerate(plan.events)}
    return events, dict(agents)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--plan", default=str(ROOT / "plans" / "barrett_two_arm.yaml"))
    p.add_argument("--sizes", type=int, nargs="+", default=[64, 500, 2000, 8000], help="candidate sets to draw")
    p.add_argument("--schedules", type=int, default=200)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--full", action="store_true", help="also replay on every component (enumerated: small plans only)")
    args = p.parse_args(argv)
    from chaski_core.diagram import decision_diagram
    from chaski_core.dispatch import CandidateTable
    from chaski_core.plan import load_plan
    from chaski_core.sample import sampled_components
    from chaski_core.trace import Trace, check_trace, replay

    plan = load_plan(args.plan)
    dg = decision_diagram(plan)
    total = dg.components_feasible
    sizes = sorted(set(args.sizes) | ({total} if args.full else set()))
    tables = {}
    for n in sizes:
        t0 = time.perf_counter()
        tables[n] = CandidateTable.from_components(sampled_components(dg, n))
        print(f"{plan.name}: {tables[n].K} of {total} candidates drawn in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    rng = random.Random(args.seed)
    accepted = dict.fromkeys(sizes, 0)
    for i in range(args.schedules):
        events, agents = draw_schedule(dg, rng)
        trace = Trace(plan.name, events, agents)
        bad = check_trace(plan, trace)
        if bad:
            raise SystemExit(f"schedule {i} breaks the plan: {bad[:3]}")
        for n in sizes:
            accepted[n] += replay(tables[n], trace).accepted
        if sys.stderr.isatty():
            print(f"\r{i + 1}/{args.schedules}", end="", file=sys.stderr)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    print(f"{plan.name}: {total} components; {args.schedules} schedules of uniformly drawn components (seed {args.seed})")
    print(f"{'candidates':>10} {'share of components':>20} {'schedules accepted':>19}")
    for n in sizes:
        k = tables[n].K
        print(f"{k:>10} {k / total:>20.4%} {accepted[n] / args.schedules:>19.1%}")
    if args.full and accepted[total] != args.schedules:
        print(f"the whole set refused {args.schedules - accepted[total]} schedules: NOT maximally flexible")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
