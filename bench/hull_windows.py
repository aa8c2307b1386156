"""What drawn candidates give up, in seconds of window, and what an exact window costs on the diagram.

    nice .venv/bin/python bench/hull_windows.py                                  # two-arm and six balls
    nice .venv/bin/python bench/hull_windows.py --plan plans/barrett_two_arm.yaml --sizes 500 31464

A run of ``chaski simulate --candidates N`` (in-process, ``chaski_core.sim``) gives a trace. After
each instant of it (the history: every event executed by then, with its time and performer), each
event not yet executed has two windows:

* the exact hull (``chaski_core.hull``: the earliest and latest time it can take in some feasible
  component that agrees with the history, found by a branch and bound on the diagram's search,
  no enumeration): what a maximally flexible dispatcher would offer;
* the drawn hull: the same over the N drawn components only (their APSPs pinned to the history):
  what the dispatcher on them can offer at most.

With ``--redraw M`` a third window beside them: the drawn components that still agree, plus ``M``
components drawn anew after the instant from those that agree with the history
(``sample.agreeing_components``): what a dispatcher that tops up its candidates as it goes could offer at
most, and what the draw costs (the dispatcher that grows its table is ``chaski_core.dispatch.grow``,
measured on itself by ``bench/grow_windows.py``).

It prints how much of the exact window the drawn one keeps (width ratio, and the seconds lost at
the late end, where deadlines are), and how long each exact query took (process CPU: the queries
a dispatcher on implicit candidates would answer, against the 10 ms bound on a call). With N at
least the component count the two hulls must be equal everywhere (checked; a plan of at most
``ALL_UP_TO`` components is also run on all of them, one seed).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "chaski_core"))

from chaski_core.diagram import decision_diagram  # noqa: E402
from chaski_core.dispatch import CandidateTable  # noqa: E402
from chaski_core.hull import HullQuery  # noqa: E402
from chaski_core.plan import load_plan  # noqa: E402
from chaski_core.sample import agreeing_components, sampled_components  # noqa: E402
from chaski_core.sim import SimConfig, simulate  # noqa: E402
from chaski_core.stn import EPS, distance_matrix, floyd_warshall  # noqa: E402

PLANS = ["plans/barrett_two_arm.yaml", "plans/barrett_two_arm_6balls.yaml"]
#: plans with at most this many components are also run on all of them (one seed): both hulls must agree
ALL_UP_TO = 40_000


def drawn_apsps(comps: object, n: int) -> tuple[np.ndarray, list[dict[str, str]]]:
    mats, agents = [], []
    for c in comps.components:  # type: ignore[attr-defined]
        mats.append(floyd_warshall(distance_matrix(n, c.network)))
        agents.append(dict(c.agents))
    return np.stack(mats), agents


def drawn_hull(
    plan: object, mats: np.ndarray, agents: list[dict[str, str]], hist: dict[str, tuple[float, str]]
) -> tuple[np.ndarray, np.ndarray] | None:
    """(earliest, latest) of every event over the drawn components agreeing with ``hist``."""
    ix, owner, ep = plan.index, plan.owner, plan.index[plan.epoch]  # type: ignore[attr-defined]
    keep = np.array([all(owner[e] is None or a[owner[e]] == who for e, (_, who) in hist.items()) for a in agents])
    if not keep.any():
        return None
    d = mats[keep].copy()
    t0 = hist[plan.epoch][0]  # type: ignore[attr-defined]
    for e, (t, _) in hist.items():
        x = ix[e]
        if x == ep:
            continue
        for u, v, w in ((ep, x, t - t0), (x, ep, t0 - t)):
            d = np.minimum(d, d[:, :, u : u + 1] + w + d[:, v : v + 1, :])
    ok = (np.diagonal(d, axis1=1, axis2=2) >= -1e-6).all(axis=1)
    if not ok.any():
        return None
    d = d[ok]
    return t0 + (-d[:, :, ep]).min(axis=0), t0 + d[:, ep, :].max(axis=0)


class Tally:
    """How one kind of drawn window compares with the exact one."""

    def __init__(self) -> None:
        self.ratios: list[float] = []
        self.lost: list[float] = []
        self.equal = self.pairs = self.open_ends = 0

    def add(self, lo: float, hi: float, dlo: float, dhi: float) -> bool:
        assert lo <= dlo + 1e-6 and dhi <= hi + 1e-6, ((lo, hi), (dlo, dhi))
        self.pairs += 1
        same = abs(lo - dlo) < 1e-3 and (hi == dhi or abs(hi - dhi) < 1e-3)
        self.equal += same
        if math.isinf(hi):
            self.open_ends += 1
        else:
            self.lost.append(hi - dhi)
            if hi - lo > EPS:
                self.ratios.append((dhi - dlo) / (hi - lo))
        return same

    def lines(self, what: str) -> list[str]:
        out = [f"    {what}: {self.equal} of {self.pairs} equal to the exact hull ({100 * self.equal / self.pairs:.1f}%)"]
        if self.ratios:
            out.append(
                f"      width / exact width: median {statistics.median(self.ratios):.3f}, p10 {np.percentile(self.ratios, 10):.3f}, "
                f"min {min(self.ratios):.3f}; seconds lost at the late end: median {statistics.median(self.lost):.2f}, "
                f"p90 {np.percentile(self.lost, 90):.2f}, max {max(self.lost):.2f}"
            )
        return out


def run(path: str, sizes: list[int], seeds: list[int], redraw: int = 0) -> list[str]:
    plan = load_plan(ROOT / path)
    t = time.perf_counter()
    dg = decision_diagram(plan)
    out = [f"{plan.name}: {dg.components_feasible} components, diagram {time.perf_counter() - t:.1f} s"]
    n = len(plan.events)
    every = [dg.components_feasible] if dg.components_feasible <= ALL_UP_TO and dg.components_feasible not in sizes else []
    for size in [*sizes, *every]:
        if size in every:
            seeds = seeds[:1]  # the check that both hulls agree when every component is drawn
        comps = sampled_components(dg, size)
        mats, agents = drawn_apsps(comps, n)
        table = CandidateTable.from_components(comps)
        drawn = Tally()
        first_pairs = first_equal = 0
        cpu, nodes = [], []
        topped, draw_cpu = Tally(), []
        for seed in seeds:
            res = simulate(table, SimConfig(seed=seed))
            if not res.completed:
                out.append(f"  N={size} seed {seed}: the run did not complete ({res.reason})")
                continue
            first = True
            events = res.trace.events
            instants = sorted({t for t, _ in events.values()})
            for now in instants[:-1]:
                if now > instants[0]:
                    first = False
                hist = {e: (t, who) for e, (t, who) in events.items() if t <= now + 1e-9}
                got = drawn_hull(plan, mats, agents, hist)
                assert got is not None, "the run's own components agree with its trace"
                q = HullQuery(plan, hist)
                both = None
                if redraw:
                    c0 = time.process_time()
                    fresh = agreeing_components(plan, hist, redraw, seed=len(hist))
                    draw_cpu.append(time.process_time() - c0)
                    extra, extra_agents = drawn_apsps(fresh, n)
                    both = drawn_hull(plan, np.concatenate([mats, extra]), agents + extra_agents, hist)
                    assert both is not None
                for e in plan.events:
                    if e in hist:
                        continue
                    x = plan.index[e]
                    bounds = []
                    for side in (q.earliest, q.latest):
                        c0 = time.process_time()
                        bounds.append(side(e))
                        cpu.append(time.process_time() - c0)
                        nodes.append(q.last.expanded)
                    lo, hi = bounds
                    dlo, dhi = float(got[0][x]), float(got[1][x])
                    if both is not None:
                        topped.add(lo, hi, float(both[0][x]), float(both[1][x]))
                    same = drawn.add(lo, hi, dlo, dhi)
                    if first:
                        first_pairs += 1
                        first_equal += same
        if not drawn.pairs:
            continue
        pairs, equal, ratios, lost = drawn.pairs, drawn.equal, drawn.ratios, drawn.lost
        if size >= dg.components_feasible:
            assert equal == pairs, f"every component drawn, yet {pairs - equal} of {pairs} windows differ"
        ms = sorted(1e3 * c for c in cpu)
        out.append(
            f"  N={size} ({len(comps.components)} drawn), seeds {seeds}: "
            f"{pairs} (instant, event) windows, "
            f"{equal} equal to the exact hull ({100 * equal / pairs:.1f}%; after the epoch {first_equal} of {first_pairs}), "
            f"{drawn.open_ends} without a latest time"
        )
        if ratios:
            out.append(
                f"    drawn width / exact width: median {statistics.median(ratios):.3f}, p10 {np.percentile(ratios, 10):.3f}, "
                f"min {min(ratios):.3f}; seconds lost at the late end: median {statistics.median(lost):.2f}, "
                f"p90 {np.percentile(lost, 90):.2f}, max {max(lost):.2f}"
            )
        if topped.pairs:
            out += topped.lines(f"topped up after each instant with {redraw} drawn anew")
            dc = sorted(1e3 * c for c in draw_cpu)
            out.append(f"      the draw of {redraw} (process CPU): median {statistics.median(dc):.1f} ms, max {dc[-1]:.1f}")
        out.append(
            f"    exact query, an earliest or a latest time ({len(ms)}, process CPU): median {statistics.median(ms):.2f} ms, "
            f"p99 {np.percentile(ms, 99):.2f}, max {ms[-1]:.2f}; search nodes expanded median "
            f"{statistics.median(nodes):.0f}, max {max(nodes)}"
        )
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plan", action="append", help="plan file(s), relative to the repository (default: two-arm, six balls)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 2000])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument(
        "--redraw", type=int, default=0, help="also top the drawn set up with this many drawn anew after each instant"
    )
    args = ap.parse_args(argv)
    for path in args.plan or PLANS:
        for line in run(path, args.sizes, args.seeds, args.redraw):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
