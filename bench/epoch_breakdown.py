"""Where the first event's time goes, trie against component STNs: the propagation and the rest.

    nice .venv/bin/python bench/epoch_breakdown.py                       # n = 16 loose (10 plans) and two-arm
    nice .venv/bin/python bench/epoch_breakdown.py --sizes 16 --category beyond

The bench's first-event latency (``chaski_core.bench.first_event_latency``: the epoch's claim
settled, its time propagated, the enabled events and their windows gathered, every candidate
alive) is split here into the one-step propagation of the epoch (``ExecutionState._propagate``:
S and the record edges incident to it, the part proportional to the encoding's constraints) and
everything else (pruning, enablement, window folds, the settle windows and promises the grant
reads: work per event and per candidate, the same on both sides for one candidate count). The
propagation is timed by wrapping the method, not by changing it. Median of ``--repeats`` fresh
dispatchers per side, both sides of a plan measured alternately in one process.

It prints per plan the component count, the epoch's record edges on each side, and each side's
propagation and rest in ms with their ratios: the latency ratio is at most what the propagation
ratio allows once the rest is as large as it is.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "chaski_core"))

from chaski_core.baseline import component_stns  # noqa: E402
from chaski_core.bench import _first_dispatcher, draw_plans  # noqa: E402
from chaski_core.compile import ica_map  # noqa: E402
from chaski_core.dispatch import CandidateTable, Output  # noqa: E402
from chaski_core.plan import Plan, load_plan  # noqa: E402


def epoch_edges(table: CandidateTable) -> int:
    x = table.epoch
    return int(table.out.slots(x).size + table.inc.slots(x).size)


def split(table: CandidateTable, repeats: int) -> tuple[float, float]:
    """(propagation, total) seconds of one cold first event, medians over fresh dispatchers."""
    prop, total = [], []
    for _ in range(repeats):
        d, claim = _first_dispatcher(table, cold=True)
        spent = [0.0]
        inner = d.state._propagate

        def timed(x: int, at: float, inner: Any = inner, spent: list[float] = spent) -> None:
            t0 = time.perf_counter()
            inner(x, at)
            spent[0] += time.perf_counter() - t0

        d.state._propagate = timed  # type: ignore[method-assign]
        t0 = time.perf_counter()
        d.claims._grant_or_reject(claim, Output())
        d.enabled_windows()
        total.append(time.perf_counter() - t0)
        prop.append(spent[0])
    return statistics.median(prop), statistics.median(total)


def measure(name: str, plan: Plan, repeats: int) -> str:
    trie = CandidateTable.from_compiled(ica_map(plan))
    stns = CandidateTable.from_components(component_stns(plan))
    (pt, tt), (pb, tb) = split(trie, 1), split(stns, 1)  # warm both (numba, caches)
    (pt, tt), (pb, tb) = split(trie, repeats), split(stns, repeats)
    et, eb = epoch_edges(trie), epoch_edges(stns)
    rt, rb = tt - pt, tb - pb
    return (
        f"{name:<28} {trie.K:>7} {et:>8} {eb:>9} {eb / et:>6.1f} | "
        f"{1e3 * pt:>7.3f} {1e3 * pb:>7.3f} {pb / pt:>6.1f} | {1e3 * rt:>7.3f} {1e3 * rb:>7.3f} {rb / rt:>6.1f} | "
        f"{1e3 * tt:>7.3f} {1e3 * tb:>7.3f} {tb / tt:>6.1f}"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[16])
    ap.add_argument("--category", default="loose")
    ap.add_argument("--plans", type=int, default=10)
    ap.add_argument("--max-draws", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--scenario", default="plans/barrett_two_arm.yaml", help="a plan file too ('' for none)")
    args = ap.parse_args(argv)
    print(
        f"{'plan':<28} {'comps':>7} {'epoch edges: trie':>8} {'STNs':>9} {'x':>6} | "
        f"{'propagation ms: trie':>7} {'STNs':>7} {'x':>6} | {'rest ms: trie':>7} {'STNs':>7} {'x':>6} | "
        f"{'first event ms: trie':>7} {'STNs':>7} {'x':>6}"
    )
    for n in args.sizes:
        found, _ = draw_plans(n, 2, args.plans, args.max_draws, beyond=args.category == "beyond")
        for seed, plan in found.get(args.category, []):
            print(measure(f"n={n} {args.category} seed {seed}", plan, args.repeats), flush=True)
    if args.scenario:
        plan = load_plan(ROOT / args.scenario)
        print(measure(plan.name, plan, args.repeats), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
