"""The component-STN baseline (Tsamardinos, Pollack & Ganchev 2001).

One minimal dispatchable STN per feasible component STN: the representation ICA-MAP is
measured against. Built independently of ICA-MAP: components are enumerated by inserting each
activity, in turn, into some position of some capable agent's sequence, so every (assignment,
synchronization) pair arises exactly once; each insertion adds its duration and the two
orderings with its neighbours to an incrementally maintained APSP matrix, which prunes a
partial component the moment it is inconsistent. Each complete consistent component is
compiled to minimal dispatchable form by the triangle rule.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from .compile import EdgeList, relaxed_edges
from .errors import InfeasiblePlanError, NegativeCycle
from .plan import Plan
from .stn import (
    Matrix,
    add_edge_apsp,
    distance_matrix,
    edges_of,
    find_negative_cycle,
    floyd_warshall,
    is_consistent,
    minimal_dispatchable,
    simultaneous_groups,
)

__all__ = ["ComponentSTN", "ComponentSTNSet", "component_apsp", "component_stn", "component_stns"]


@dataclass(frozen=True)
class ComponentSTN:
    """A feasible component: who does what, in which order, and its minimal dispatchable network."""

    agents: Mapping[str, str]
    orders: Mapping[str, tuple[str, ...]]
    network: EdgeList
    simultaneous: tuple[tuple[int, ...], ...] = ()


@dataclass(frozen=True)
class ComponentSTNSet:
    """Every feasible component STN of a plan, each compiled on its own."""

    plan: Plan
    components: tuple[ComponentSTN, ...]
    seconds: float

    @property
    def components_feasible(self) -> int:
        return len(self.components)

    @property
    def assignments_feasible(self) -> int:
        return len({tuple(sorted(c.agents.items())) for c in self.components})

    @property
    def constraints(self) -> int:
        """Edges of all the minimal dispatchable networks together."""
        return sum(len(c.network) for c in self.components)


def component_stn(
    agents: Mapping[str, str],
    orders: Mapping[str, tuple[str, ...]],
    apsp: Matrix,
    pool: dict[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]],
) -> ComponentSTN:
    """One component compiled on its own from its APSP: its minimal dispatchable network and its
    simultaneous groups (``pool`` shares equal group patterns between components)."""
    net = minimal_dispatchable(apsp)
    np.fill_diagonal(net, np.inf)
    groups = simultaneous_groups(apsp)
    return ComponentSTN(agents, orders, EdgeList(edges_of(net)), pool.setdefault(groups, groups))


def component_apsp(plan: Plan, agents: Mapping[str, str], orders: Mapping[str, tuple[str, ...]]) -> Matrix | None:
    """The APSP of one component, given who does each activity and each agent's order: the
    relaxed root with each duration and each order edge added, as the enumeration below adds
    them; None if they are inconsistent."""
    ix = plan.index
    acts = {a.id: a for a in plan.activities}
    d = floyd_warshall(distance_matrix(len(plan.events), relaxed_edges(plan)))
    for act_id, agent in agents.items():
        act = acts[act_id]
        if agent not in act.options:
            return None
        lo, hi = act.options[agent]
        if not (add_edge_apsp(d, ix[act.start], ix[act.end], hi) and add_edge_apsp(d, ix[act.end], ix[act.start], -lo)):
            return None
    for seq in orders.values():
        for before, after in itertools.pairwise(seq):
            if not add_edge_apsp(d, ix[acts[after].start], ix[acts[before].end], 0.0):
                return None
    return d if is_consistent(d) else None


def component_stns(plan: Plan, progress: Callable[[float], None] | None = None) -> ComponentSTNSet:
    """Enumerate and compile every feasible component STN of ``plan``.

    Raises InfeasiblePlanError if there is none. ``progress`` is called once per activity
    placement tried at the top level of the search.
    """
    t0 = time.perf_counter()
    n = len(plan.events)
    ix = plan.index
    relaxed = relaxed_edges(plan)
    # Durations are fixed per placement below; start from the constraints and epoch alone,
    # but with the hull so the root is exactly the relaxation.
    root = floyd_warshall(distance_matrix(n, relaxed))
    if not is_consistent(root):
        cycle: NegativeCycle | None = find_negative_cycle(n, relaxed, plan.events)
        raise InfeasiblePlanError("infeasible: even the relaxed plan is inconsistent", cycle)
    acts = plan.activities
    seqs: dict[str, list[int]] = {a: [] for a in plan.agents}  # activity indices in order
    choice: dict[str, str] = {}
    found: list[ComponentSTN] = []
    pool: dict[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]] = {}

    def place(k: int, d: Matrix) -> None:
        if k == len(acts):
            orders = {a: tuple(acts[i].id for i in seq) for a, seq in seqs.items()}
            found.append(component_stn(dict(choice), orders, d, pool))
            return
        act = acts[k]
        s, e = ix[act.start], ix[act.end]
        for agent, (lo, hi) in act.options.items():
            seq = seqs[agent]
            for pos in range(len(seq) + 1):
                d2 = d.copy()
                ok = add_edge_apsp(d2, s, e, hi) and add_edge_apsp(d2, e, s, -lo)
                if ok and pos > 0:  # predecessor's end <= this start
                    ok = add_edge_apsp(d2, s, ix[acts[seq[pos - 1]].end], 0.0)
                if ok and pos < len(seq):  # this end <= successor's start
                    ok = add_edge_apsp(d2, ix[acts[seq[pos]].start], e, 0.0)
                if ok:
                    seq.insert(pos, k)
                    choice[act.id] = agent
                    place(k + 1, d2)
                    del choice[act.id]
                    seq.pop(pos)
                if progress and k == 0:
                    progress(1)

    place(0, root)
    if not found:
        raise InfeasiblePlanError("infeasible: no feasible component STN")
    return ComponentSTNSet(plan, tuple(found), time.perf_counter() - t0)
