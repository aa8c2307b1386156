"""What one agent's dispatcher holds after ``Dispatcher.prepare()``: traced memory and RSS.

    nice .venv/bin/python bench/claim_memory.py [plans/barrett_two_arm.yaml] [--settle 0.05]

Each agent of the plan is measured in a fresh subprocess, as a chaski node runs it: the plan is
compiled and laid out (``CandidateTable``) first, then tracemalloc starts and the agent's
dispatcher is made and prepared. Printed per agent: the memory traced right after ``prepare()``
(what it still holds) and at its peak, the process's resident set after it (VmRSS) and its high
water mark (VmHWM), and the bytes of the claim stacks (``CandidateTable.claim_cache``) and of the
claim graph's weights (``paths.Edges``), with how many of the stacks' bytes are the graph's own
(``np.shares_memory``: held once, not twice).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

__all__ = ["main"]


def _status(field: str) -> float:
    """A field of /proc/self/status, in MiB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _worker(plan_path: str, agent: str, settle: float) -> dict[str, float | str]:
    import tracemalloc

    import numpy as np
    import yaml

    from chaski_core import ica_map, parse_plan
    from chaski_core.dispatch import CandidateTable, Dispatcher
    from chaski_core.dispatch import settle as settle_module

    table = CandidateTable.from_compiled(ica_map(parse_plan(yaml.safe_load(Path(plan_path).read_text()))))
    tracemalloc.start()
    d = Dispatcher(table, agent, settle=settle)
    d.prepare()
    held, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    graph = settle_module._GRAPHS[table][settle].edges
    stacks = [w for (s, _), (_, w) in table.claim_cache.items() if s == settle]
    shared = sum(w.nbytes for w in stacks if np.shares_memory(w, graph.w))
    return {
        "agent": agent,
        "K": table.K,
        "traced_mib": held / 2**20,
        "traced_peak_mib": peak / 2**20,
        "rss_mib": _status("VmRSS"),
        "hwm_mib": _status("VmHWM"),
        "stacks_mib": sum(w.nbytes for w in stacks) / 2**20,
        "graph_w_mib": graph.w.nbytes / 2**20,
        "stacks_in_graph_mib": shared / 2**20,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("plan", nargs="?", default=str(ROOT / "plans" / "barrett_two_arm.yaml"))
    ap.add_argument("--settle", type=float, default=0.05)
    ap.add_argument("--worker", nargs=2, metavar=("PLAN", "AGENT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(_worker(args.worker[0], args.worker[1], args.settle)))
        return
    import yaml

    agents = yaml.safe_load(Path(args.plan).read_text())["agents"]
    print(
        f"{'agent':<8} {'K':>6} {'traced':>9} {'peak':>9} {'RSS':>9} {'HWM':>9} {'stacks':>9} {'graph w':>9} {'shared':>9}  (MiB)"
    )
    for agent in agents:
        cmd = [sys.executable, __file__, "--settle", str(args.settle), "--worker", args.plan, agent]
        row = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.splitlines()[-1])
        print(
            f"{row['agent']:<8} {row['K']:>6} {row['traced_mib']:>9.1f} {row['traced_peak_mib']:>9.1f} {row['rss_mib']:>9.1f}"
            f" {row['hwm_mib']:>9.1f} {row['stacks_mib']:>9.1f} {row['graph_w_mib']:>9.1f} {row['stacks_in_graph_mib']:>9.1f}"
        )


if __name__ == "__main__":
    main()
