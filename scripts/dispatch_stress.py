"""How often does distributed dispatch fail on feasible plans, and is every completed run valid?

Seeded, so anyone can rerun it:  .venv/bin/python scripts/dispatch_stress.py [PLANS [FIRST_SEED]]
Plans are the benchmark's random structured plans with 3-6 activities and 2-3 agents; each is
simulated twice (no delay; 10 ms delay + 20 ms jitter + 30% duplicates). Every completed trace is
checked against the plan's semantics with `chaski_core.trace.check_trace`, and run once more with
the dispatchers moved onto the live candidates on every prune (``reroot=1.0``): the run must not
change at all.
"""

from __future__ import annotations

import collections
import sys

from chaski_core import InfeasiblePlanError, ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable
from chaski_core.sim import SimConfig, simulate
from chaski_core.trace import check_trace


def main(plans: int, first: int = 0) -> None:
    runs = invalid = infeasible = differ = 0
    failures: collections.Counter[str] = collections.Counter()
    failed: list[str] = []
    for seed in range(first, first + plans):
        doc = random_plan(3 + seed % 4, 2 + seed % 2, seed)
        plan = parse_plan(doc)
        try:
            table = CandidateTable.from_compiled(ica_map(plan))
        except InfeasiblePlanError:
            infeasible += 1
            continue
        for net in ({"delay": 0.0}, {"delay": 0.01, "jitter": 0.02, "duplicate": 0.3}):
            result = simulate(table, SimConfig(seed=seed, **net))
            runs += 1
            if not result.completed or not result.agents_agree:
                failures[(result.reason or "agents disagree").split(":")[0]] += 1
                failed.append(f"seed {seed} {net}: {result.reason or 'agents disagree'}")
            elif check_trace(plan, result.trace):
                invalid += 1
            moved = simulate(table, SimConfig(seed=seed, reroot=1.0, **net))
            if moved.histories != result.histories or moved.logs != result.logs:
                differ += 1
                failed.append(f"seed {seed} {net}: re-rooting changed the run")
    print(
        f"{plans} plans ({infeasible} infeasible), {runs} runs: "
        f"{sum(failures.values())} failed, {invalid} invalid traces, "
        f"{differ} changed by re-rooting"
    )
    for reason, count in failures.most_common():
        print(f"  {count:4d}  {reason}")
    for line in failed:
        print(f"  failed: {line}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200, int(sys.argv[2]) if len(sys.argv) > 2 else 0)
