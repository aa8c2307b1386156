"""Check the symmetric count of chaski bench --scenario without the symmetry: build every component
STN from its decision-diagram path and sum the minimal dispatchable edges.

Usage: nice -n 19 .venv/bin/python bench/component_stn_walk.py PLAN...
"""

from __future__ import annotations

import sys

from chaski_core.diagram import decision_diagram
from chaski_core.plan import load_plan
from chaski_core.scenarios import component_stn_count


def main() -> int:
    for path in sys.argv[1:]:
        dg = decision_diagram(load_plan(path))
        walk = component_stn_count(dg, symmetric=False)
        sym = component_stn_count(dg)
        same = "equal" if walk.constraints == sym.constraints else "DIFFERENT"
        print(
            f"{path}: every one of {walk.canonical} component STNs: {walk.constraints} constraints in {walk.seconds:.0f} s; "
            f"one per orbit ({sym.canonical}): {sym.constraints} in {sym.seconds:.0f} s ({same})",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
