"""A bounded set of candidates drawn from the decision diagram: dispatch past the component count.

This module owns :func:`sampled_components`, :func:`agreeing_components` and :func:`window_witnesses`: ``n`` of a plan's feasible components, one per
feasible task assignment first (:func:`assignment_representatives`: so every assignment the plan
allows stays open to the dispatcher, the paper's just-in-time assignment, while ``n`` is at least
their number), then spread evenly over the diagram's path order (path ``i * M // n``, of ``M``
in all), each compiled to its minimal dispatchable network as the component-STN baseline
(chaski_core.baseline) compiles its own. The dispatcher runs on them unchanged (``CandidateTable.from_components``), so
a plan with millions of components (six shared balls: 4,902,912) dispatches on a few thousand.

What is kept and what is given up. Every kept candidate is a feasible component, and the
dispatcher only executes what some live candidate allows, with its promises and D-aware windows
taken over the candidates it has: on any set of consistent candidates it stays sound; free of dead
ends as far as the stress has looked, which on one or two drawn candidates (no other schedule to
fall back on) found two that the full tables never showed, both mended (the README's "eleventh"
and "twelfth"). It is not maximally flexible: a schedule that only dropped components
allow is refused (``chaski replay`` says so), unless the table grows (``dispatch.grow``). With ``n >= M`` every component is kept, in the diagram's
order. The draw is a function of the plan and ``n`` alone, so every agent keeps the same set.

After a partial execution, :func:`agreeing_components` draws ``n`` components that agree with the
history (``chaski_core.hull``'s search, no enumeration): the candidates a dispatcher would top its
table up with as executions prune the drawn ones (``chaski_core.dispatch.grow``;
``bench/hull_windows.py --redraw`` and ``bench/grow_windows.py`` measure what it gives back).
:func:`window_witnesses` finds, for each event not executed yet, a component that lets it happen
at its exact earliest time and one at its latest (``HullQuery.witnesses``): a table that holds
them offers every event its exact window, as a maximally flexible dispatcher does, at that history.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

from .baseline import ComponentSTNSet, component_apsp, component_stn
from .diagram import Diagram
from .errors import ChaskiError
from .hull import History, HullQuery
from .plan import Plan

__all__ = ["agreeing_components", "assignment_representatives", "sampled_components", "window_witnesses"]


def sampled_components(dg: Diagram, n: int) -> ComponentSTNSet:
    """``n`` of the diagram's components (all of them if it has no more): one per feasible task
    assignment first (:func:`assignment_representatives`), then spread evenly over its paths."""
    if n < 1:
        raise ChaskiError(f"a candidate set needs at least one candidate, not {n}")
    t0 = time.perf_counter()
    total = dg.components_feasible
    if n >= total:
        picks: list[int] = list(range(total))
    else:
        reps = assignment_representatives(dg)
        if len(reps) >= n:
            picks = sorted(reps[i * len(reps) // n] for i in range(n))
        else:
            chosen = set(reps)
            for i in range(n):  # n distinct indices, evenly spread, until n are chosen
                if len(chosen) == n:
                    break
                chosen.add(i * total // n)
            rest = (x for x in range(total) if x not in chosen)
            while len(chosen) < n:  # the spread met representatives: the first paths not chosen
                chosen.add(next(rest))
            picks = sorted(chosen)
    pool: dict[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]] = {}
    found = []
    for index in picks:
        arcs = dg.path(index)
        agents, orders = dg.decode(arcs)
        found.append(component_stn(agents, orders, dg.apsp(arcs), pool))
    return ComponentSTNSet(dg.plan, tuple(found), time.perf_counter() - t0)


def agreeing_components(plan: Plan, history: History, n: int, seed: int = 0) -> ComponentSTNSet:
    """``n`` distinct feasible components that agree with ``history`` (all of them if fewer do;
    none if none does), drawn by ``HullQuery.sample`` with ``seed``, each compiled as the baseline
    compiles its own. A function of the plan, the history, ``n`` and ``seed``."""
    t0 = time.perf_counter()
    pool: dict[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]] = {}
    found = []
    for agents, orders in HullQuery(plan, history).sample(n, seed):
        apsp = component_apsp(plan, agents, orders)
        if apsp is None:
            raise ChaskiError(f"internal: {plan.name}: a component the search found is inconsistent: {agents} {orders}")
        found.append(component_stn(agents, orders, apsp, pool))
    return ComponentSTNSet(plan, tuple(found), time.perf_counter() - t0)


def window_witnesses(plan: Plan, history: History, known: Mapping[str, tuple[float, float]] | None = None) -> ComponentSTNSet:
    """For each event not in ``history``, in the plan's order, a feasible component that agrees with
    it in which the event takes its earliest time and one in which it takes its latest, each once
    (``HullQuery.witnesses``), compiled as the baseline compiles its own; with ``known`` (per event
    a window that components at hand already give), only where the exact bound lies beyond it.
    A function of the plan, the history and ``known`` alone."""
    t0 = time.perf_counter()
    q = HullQuery(plan, history)
    pool: dict[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]] = {}
    seen: set[tuple[tuple[str, ...], tuple[tuple[str, tuple[str, ...]], ...]]] = set()
    found = []
    if q.consistent:
        for e in plan.events:
            if e in history:
                continue
            for got in q.witnesses(e, None if known is None else known.get(e)):
                if got is None:
                    continue
                agents, orders = got
                key = (tuple(agents[a.id] for a in plan.activities), tuple(sorted((g, tuple(s)) for g, s in orders.items())))
                if key in seen:
                    continue
                seen.add(key)
                apsp = component_apsp(plan, agents, orders)
                if apsp is None:
                    raise ChaskiError(f"internal: {plan.name}: a witness the search found is inconsistent: {agents} {orders}")
                found.append(component_stn(agents, orders, apsp, pool))
    return ComponentSTNSet(plan, tuple(found), time.perf_counter() - t0)


def assignment_representatives(dg: Diagram) -> list[int]:
    """Per feasible task assignment, the index (in :meth:`Diagram.path` order) of its first path.

    The assignments are walked on the diagram determinized on agents (as
    ``Diagram.assignments_feasible`` counts them); each one's first path is then the descent that
    takes, at every node, the first arc of the assignment's agent that can still complete it.
    """
    depth_of = len(dg.order)
    out: list[int] = []

    def assignments(states: frozenset[int], depth: int, prefix: list[str]) -> None:
        if depth == depth_of:
            out.append(first_path(tuple(prefix)))
            return
        by_agent: dict[str, set[int]] = {}
        for node in states:
            for arc in dg.arcs[node]:
                by_agent.setdefault(arc.agent, set()).add(arc.child)
        for agent in sorted(by_agent):
            prefix.append(agent)
            assignments(frozenset(by_agent[agent]), depth + 1, prefix)
            prefix.pop()

    def first_path(agents: tuple[str, ...]) -> int:
        can: dict[tuple[int, int], bool] = {}

        def completes(node: int, depth: int) -> bool:
            if depth == depth_of:
                return True
            key = (node, depth)
            if key not in can:
                can[key] = any(a.agent == agents[depth] and completes(a.child, depth + 1) for a in dg.arcs[node])
            return can[key]

        index, node = 0, dg.root
        for depth in range(depth_of):
            for arc in dg.arcs[node]:
                if arc.agent == agents[depth] and completes(arc.child, depth + 1):
                    node = arc.child
                    break
                index += dg.counts[arc.child]
        return index

    assignments(frozenset({dg.root}), 0, [])
    return sorted(out)
