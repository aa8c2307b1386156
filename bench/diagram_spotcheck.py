"""Spot-check the decision diagram on a plan too large for the brute force to enumerate.

Draws candidates uniformly by rank (Diagram.path) and checks each against tests/brute.py: the
component is consistent, S plus the path's constraints has the component's APSP, and so does
the network ICA-MAP would hold for it (Diagram.dispatchable).

Usage: nice -n 19 .venv/bin/python bench/diagram_spotcheck.py PLAN [--samples N] [--seed S]
"""

from __future__ import annotations

import argparse
import random
import sys
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import brute

from chaski_core import parse_plan
from chaski_core.diagram import decision_diagram
from chaski_core.stn import floyd_warshall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plan")
    ap.add_argument("--samples", type=int, default=30)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    doc = yaml.safe_load(Path(args.plan).read_text())
    dg = decision_diagram(parse_plan(doc))
    events = brute.events_of(doc)
    assert events == list(dg.plan.events)
    ix = {e: j for j, e in enumerate(events)}
    rng = random.Random(args.seed)
    bad = 0
    for _ in range(args.samples):
        path = dg.path(rng.randrange(dg.components_feasible))
        agents, orders = dg.decode(path)
        cons = brute.component_constraints(doc, agents, orders)
        t = np.full((len(events), len(events)), np.inf)
        np.fill_diagonal(t, 0.0)
        for u, v, lo, hi in cons:
            t[ix[u], ix[v]] = min(t[ix[u], ix[v]], hi)
            t[ix[v], ix[u]] = min(t[ix[v], ix[u]], -lo)
        truth = floyd_warshall(t)
        w = dg.dispatchable(path)
        np.fill_diagonal(w, 0.0)
        ok = brute.consistent(events, cons) and np.allclose(dg.apsp(path), truth) and np.allclose(floyd_warshall(w), truth)
        bad += not ok
    print(f"{args.plan}: {args.samples} candidates drawn of {dg.components_feasible}; {bad} wrong")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
