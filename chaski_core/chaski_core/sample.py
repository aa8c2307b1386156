"""A bounded set of candidates drawn from the decision diagram: dispatch past the component count.

This module owns :func:`sampled_components`: ``n`` of a plan's feasible components, spread evenly
over the diagram's path order (path ``i * M // n`` for ``i < n``, of ``M`` in all), each compiled
to its minimal dispatchable network as the component-STN baseline (chaski_core.baseline)
compiles its own. The dispatcher runs on them unchanged (``CandidateTable.from_components``), so
a plan with millions of components (six shared balls: 4,902,912) dispatches on a few thousand.

What is kept and what is given up. Every kept candidate is a feasible component, and the
dispatcher only executes what some live candidate allows, with its promises and D-aware windows
taken over the candidates it has: on any set of consistent candidates it stays sound and free of
dead ends. It is not maximally flexible: a schedule that only dropped components allow is
refused (``chaski replay`` says so). With ``n >= M`` every component is kept, in the diagram's
order. The draw is a function of the plan and ``n`` alone, so every agent keeps the same set.
"""

from __future__ import annotations

import time

import numpy as np

from .baseline import ComponentSTN, ComponentSTNSet
from .compile import EdgeList
from .diagram import Diagram
from .errors import ChaskiError
from .stn import edges_of, minimal_dispatchable, simultaneous_groups

__all__ = ["sampled_components"]


def sampled_components(dg: Diagram, n: int) -> ComponentSTNSet:
    """``n`` of the diagram's components (all of them if it has no more), spread evenly over its paths."""
    if n < 1:
        raise ChaskiError(f"a candidate set needs at least one candidate, not {n}")
    t0 = time.perf_counter()
    total = dg.components_feasible
    picks = range(total) if n >= total else (i * total // n for i in range(n))
    pool: dict[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]] = {}
    found = []
    for index in picks:
        arcs = dg.path(index)
        agents, orders = dg.decode(arcs)
        d = dg.apsp(arcs)
        net = minimal_dispatchable(d)
        np.fill_diagonal(net, np.inf)
        groups = simultaneous_groups(d)
        found.append(ComponentSTN(agents, orders, EdgeList(edges_of(net)), pool.setdefault(groups, groups)))
    return ComponentSTNSet(dg.plan, tuple(found), time.perf_counter() - t0)
