"""The decision diagram against ICA-MAP's trie on whole plans: seconds, peak memory, what is stored.

Each run is its own process (so its peak resident memory is its own), limited to 6 GB of
address space and to ``--timeout`` seconds (a trie run that does not finish is reported so).

Usage: nice -n 19 .venv/bin/python bench/diagram_scale.py [--timeout S] [--no-trie] PLAN...
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

CHILD = r"""
import json, resource, sys, time
from chaski_core.plan import load_plan
plan = load_plan(sys.argv[1])
t0 = time.perf_counter()
if sys.argv[2] == "diagram":
    from chaski_core.diagram import decision_diagram
    dg = decision_diagram(plan)
    out = {"components": dg.components_feasible, "assignments": dg.assignments_feasible,
           "nodes": dg.stats.nodes, "arcs": dg.stats.arcs, "records": dg.stats.records,
           "search_nodes": dg.stats.expanded}
else:
    from chaski_core.compile import ica_map
    c = ica_map(plan)
    out = {"components": c.components_feasible, "assignments": c.stats.assignments_feasible,
           "nodes": len(c.nodes), "arcs": len(c.nodes) - 1, "records": c.constraints_compact - len(c.s),
           "search_nodes": c.stats.search_nodes}
out["seconds"] = time.perf_counter() - t0
out["peak_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""

LIMIT = 6_000_000_000


def _limit() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT, LIMIT))


def run(plan: str, method: str, timeout: float) -> dict[str, object]:
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            [sys.executable, "-c", CHILD, plan, method],
            capture_output=True,
            text=True,
            timeout=timeout,
            preexec_fn=_limit,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return {"error": f"not finished in {timeout:g} s"}
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["?"])[-1]
        return {"error": f"exit {proc.returncode} after {time.perf_counter() - t0:.0f} s: {last}"}
    result: dict[str, object] = json.loads(proc.stdout)
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plans", nargs="+")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per run (default 300)")
    ap.add_argument("--no-trie", action="store_true", help="only the diagram")
    args = ap.parse_args()
    head = f"{'plan':<40} {'method':<8} {'components':>10} {'asg':>4} {'nodes':>8} {'arcs':>8} {'records':>9} {'search':>9} {'s':>7} {'peak MiB':>8}"
    print(head)
    for plan in args.plans:
        for method in ("diagram",) if args.no_trie else ("diagram", "trie"):
            r = run(plan, method, args.timeout)
            if "error" in r:
                print(f"{plan:<40} {method:<8} {r['error']}", flush=True)
                continue
            print(
                f"{plan:<40} {method:<8} {r['components']:>10} {r['assignments']:>4} {r['nodes']:>8} {r['arcs']:>8} "
                f"{r['records']:>9} {r['search_nodes']:>9} {r['seconds']:>7.1f} {r['peak_mib']:>8.0f}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
