"""Whole plans side by side (``chaski bench --scenario``): the component STNs, the trie, the labels
and the decision diagram, one row per plan.

The diagram (chaski_core.diagram) runs first: its exact component count decides what else is
attempted. The trie (ICA-MAP) runs only up to ``trie_budget`` components; the labels, the
dispatch tables (first-event latency, trie and component STNs), the materialized component
STNs and a simulated run only up to ``label_budget`` (a table of five balls' 379,152
candidates alone outgrows 6 GB of address space). Past a budget the cell says so instead of
running for hours.

The component STNs' constraints are always counted, without materializing the networks, by
:func:`component_stn_count`: the diagram's paths are walked, but only one candidate per orbit
of the plan's symmetry (activities that can be swapped without changing the plan, such as the
balls one arm reaches equally fast) has its network built. The swaps act freely on the
candidates (two activities never hold one place), so every orbit has ``|G|`` members, exactly
one of them canonical (each class's activities, in plan order, hold its places in place
order); a member's network is the canonical one with its events renamed. Renaming keeps the
number of minimal dispatchable edges unless the network has a rigid pair of events that are
not simultaneous (chaski_core.stn.minimal_dispatchable then breaks ties by event number): such
an orbit has each member's renamed network counted; any other counts ``|G|`` times its own.
The candidates counted times ``|G|`` are checked against the diagram's component count.

Bytes follow chaski_core.labels' measure: 16 per stored edge, 4 per index (the diagram's:
``Diagram.bytes``).
"""

from __future__ import annotations

import itertools
import math
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from .baseline import component_stns
from .bench import first_event_latency, prepared_epoch_latency, traced_peak_mib
from .compile import ica_map, relaxed_edges
from .diagram import Diagram, decision_diagram
from .dispatch import CandidateTable
from .errors import InfeasiblePlanError
from .labels import component_stn_bytes, label_plan, trie_bytes
from .plan import Activity, Plan
from .stn import EPS, Matrix, add_edge_apsp, distance_matrix, floyd_warshall, minimal_dispatchable

__all__ = [
    "LABEL_BUDGET",
    "TRIE_BUDGET",
    "StnCount",
    "component_stn_count",
    "format_scenarios",
    "interchangeable",
    "notes",
    "scenario",
]

#: Default budgets (components): five balls' 379,152 get the trie, six balls' 4,902,912 do not;
#: the two-arm scenario's 31,464 get the labels, five balls do not (13-15 min and 3.3 GB).
TRIE_BUDGET = 1_000_000
LABEL_BUDGET = 100_000

T = TypeVar("T")


def interchangeable(plan: Plan) -> tuple[tuple[str, ...], ...]:
    """Classes (two or more, in plan order) of activities any two of which can be swapped, their
    events with them, leaving the options and the constraints as they are."""
    cons = Counter((c.source, c.target, c.lo, c.hi) for c in plan.constraints)
    classes: list[list[Activity]] = []
    for act in plan.activities:
        for cls in classes:
            x = cls[0]
            if dict(x.options) != dict(act.options):
                continue
            swap = {x.start: act.start, act.start: x.start, x.end: act.end, act.end: x.end}
            if Counter((swap.get(s, s), swap.get(t, t), lo, hi) for s, t, lo, hi in cons.elements()) == cons:
                cls.append(act)
                break
        else:
            classes.append([act])
    return tuple(tuple(a.id for a in cls) for cls in classes if len(cls) > 1)


@dataclass(frozen=True)
class StnCount:
    """The component STNs' constraints (minimal dispatchable edges, all networks), counted."""

    constraints: int
    components: int
    canonical: int  # candidates whose network was built: one per orbit
    renamed: int  # of those, orbits with a rigid pair, each member counted
    symmetry: int  # |G|, the orbit size
    classes: tuple[tuple[str, ...], ...]
    seconds: float

    @property
    def bytes(self) -> int:
        return component_stn_bytes(self.constraints, self.components)


def component_stn_count(dg: Diagram, symmetric: bool = True) -> StnCount:
    """Sum the minimal dispatchable edges of every component STN over the diagram's paths, one
    canonical candidate per orbit (module docstring); ``symmetric=False`` walks every path.

    Each network is built as chaski_core.baseline builds it: the relaxed plan's APSP tightened by
    each decision's duration and orderings.
    """
    t0 = time.perf_counter()
    plan, ix = dg.plan, dg.plan.index
    classes = interchangeable(plan) if symmetric else ()
    rank = {a: (c, r) for c, cls in enumerate(classes) for r, a in enumerate(cls)}
    agent_at = {g: i for i, g in enumerate(plan.agents)}
    seqs: dict[str, list[Activity]] = {g: [] for g in plan.agents}
    placed: dict[int, list[tuple[int, str]]] = {c: [] for c in range(len(classes))}  # class -> (rank, agent)
    root = floyd_warshall(distance_matrix(len(plan.events), relaxed_edges(plan)))
    order = dg.order
    group = math.prod(math.factorial(len(c)) for c in classes)
    perms = _renamings(plan, classes)
    total = leaves = renamed = 0

    def canonical(act: Activity, agent: str, pos: int) -> bool:
        """Do the class's placed activities and ``act`` hold their places in rank order?"""
        c, r = rank[act.id]
        for r2, agent2 in placed[c]:
            if agent2 == agent:
                at = next(i for i, y in enumerate(seqs[agent]) if rank.get(y.id) == (c, r2))
                before = at < pos
            else:
                before = agent_at[agent2] < agent_at[agent]
            if before != (r2 < r):
                return False
        return True

    def visit(node: int, k: int, d: Matrix) -> None:
        nonlocal total, leaves, renamed
        if k == len(order):
            leaves += 1
            if group > 1 and _rigid(d):
                renamed += 1
                total += sum(_edges(minimal_dispatchable(d[np.ix_(p, p)])) for p in perms)
            else:
                total += group * _edges(minimal_dispatchable(d))
            return
        act = order[k]
        s, e = ix[act.start], ix[act.end]
        for arc in dg.arcs[node]:
            if act.id in rank and not canonical(act, arc.agent, arc.pos):
                continue
            lo, hi = act.options[arc.agent]
            seq = seqs[arc.agent]
            d2 = d.copy()
            ok = add_edge_apsp(d2, s, e, hi) and add_edge_apsp(d2, e, s, -lo)
            ok = ok and (arc.pos == 0 or add_edge_apsp(d2, s, ix[seq[arc.pos - 1].end], 0.0))
            ok = ok and (arc.pos == len(seq) or add_edge_apsp(d2, ix[seq[arc.pos].start], e, 0.0))
            if not ok:  # the diagram holds consistent paths only
                raise InfeasiblePlanError(f"internal: diagram path inconsistent at {act.id} by {arc.agent}")
            seq.insert(arc.pos, act)
            if act.id in rank:
                placed[rank[act.id][0]].append((rank[act.id][1], arc.agent))
            visit(arc.child, k + 1, d2)
            if act.id in rank:
                placed[rank[act.id][0]].pop()
            del seq[arc.pos]

    visit(dg.root, 0, root)
    if leaves * group != dg.components_feasible:
        raise InfeasiblePlanError(f"internal: {leaves} canonical candidates x {group} != {dg.components_feasible} components")
    return StnCount(total, dg.components_feasible, leaves, renamed, group, classes, time.perf_counter() - t0)


def _edges(net: Matrix) -> int:
    """Edges of a network (finite entries off the diagonal), as chaski_core.stn.edges_of lists them."""
    return int(np.isfinite(net).sum() - np.isfinite(np.diagonal(net)).sum())


def _rigid(d: Matrix) -> bool:
    """Has the APSP a pair of events a fixed, nonzero time apart?"""
    fixed = np.abs(d + d.T) <= EPS
    fixed &= (np.abs(d) > EPS) | (np.abs(d.T) > EPS)  # not simultaneous (nor the diagonal)
    return bool(fixed.any())


def _renamings(plan: Plan, classes: Sequence[Sequence[str]]) -> list[npt.NDArray[np.intp]]:
    """Every element of the symmetry group as a permutation of event indices."""
    ix = plan.index
    acts = {a.id: a for a in plan.activities}
    perms = [np.arange(len(plan.events))]
    for cls in classes:
        grown = []
        for p in perms:
            for image in itertools.permutations(cls):
                q = p.copy()
                for src, dst in zip(cls, image, strict=True):
                    q[ix[acts[src].start]] = ix[acts[dst].start]
                    q[ix[acts[src].end]] = ix[acts[dst].end]
                grown.append(q)
        perms = grown
    return perms


def _timed(fn: Callable[[], T]) -> tuple[T, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _skip(components: int, budget: int, option: str) -> dict[str, Any]:
    return {"skipped": f"skipped: {components} components over budget", "budget": budget, "option": option}


def scenario(
    plan: Plan,
    trie_budget: int = TRIE_BUDGET,
    label_budget: int = LABEL_BUDGET,
    memory: bool = True,
    seed: int = 1,
    repeats: int = 5,
) -> dict[str, Any]:
    """One plan's row: each encoding's constraints stored (S included), bytes, seconds, peak MiB
    (with ``memory``) and first-event latency where a dispatcher exists (trie, component STNs)."""
    from .sim import SimConfig, simulate

    dg, t_dg = _timed(lambda: decision_diagram(plan))
    n = dg.components_feasible
    row: dict[str, Any] = {"plan": plan.name, "components": n, "assignments": dg.assignments_feasible}
    row["diagram"] = {
        "constraints": dg.constraints,
        "bytes": dg.bytes,
        "seconds": t_dg,
        "nodes": dg.stats.nodes,
        "arcs": dg.stats.arcs,
    }
    if memory:
        row["diagram"]["peak_mib"] = traced_peak_mib(lambda: decision_diagram(plan))
    count = component_stn_count(dg)
    stn: dict[str, Any] = {
        "constraints": count.constraints,
        "bytes": count.bytes,
        "count_seconds": count.seconds,
        "counted_networks": count.canonical,
        "renamed": count.renamed,
        "symmetry": count.symmetry,
        "classes": [list(c) for c in count.classes],
    }
    row["component_stn"] = stn
    if n > trie_budget:
        row["trie"] = _skip(n, trie_budget, "--trie-budget")
        row["labels"] = _skip(n, label_budget, "--label-budget") if n > label_budget else row["trie"]  # labels need the trie
        return row
    compiled, t_trie = _timed(lambda: ica_map(plan))
    row["trie"] = {
        "constraints": compiled.constraints_compact,
        "bytes": trie_bytes(compiled),
        "seconds": t_trie,
        "components": compiled.components_feasible,
    }
    if n > label_budget:
        del compiled  # the peak run below would otherwise hold two tries
        if memory:
            row["trie"]["peak_mib"] = traced_peak_mib(lambda: ica_map(plan))
        row["labels"] = _skip(n, label_budget, "--label-budget")
        return row
    if memory:
        row["trie"]["peak_mib"] = traced_peak_mib(lambda: ica_map(plan))
    table = CandidateTable.from_compiled(compiled)
    row["trie"]["latency_ms"] = 1000 * first_event_latency(table, repeats)
    row["trie"]["prepared_ms"] = 1000 * prepared_epoch_latency(table, repeats)
    labeled = label_plan(compiled)
    row["labels"] = {"constraints": labeled.constraints_labeled, "bytes": labeled.bytes, "seconds": labeled.seconds}
    comps, t_comps = _timed(lambda: component_stns(plan))
    stn["seconds"] = t_comps
    stn["constraints_materialized"] = comps.constraints  # the count's check, where both exist
    stn_table = CandidateTable.from_components(comps)
    stn["latency_ms"] = 1000 * first_event_latency(stn_table, repeats)
    stn["prepared_ms"] = 1000 * prepared_epoch_latency(stn_table, repeats)
    del stn_table
    if memory:
        stn["peak_mib"] = traced_peak_mib(lambda: component_stns(plan))
    run = simulate(table, SimConfig(seed=seed, delay=0.005, jitter=0.005))
    per_event = sorted(1000 * s for s in run.latency.values())
    row["run"] = {"completed": run.completed, "ms_p50": float(np.median(per_event)) if per_event else math.nan}
    row["run"]["ms_max"] = per_event[-1] if per_event else math.nan
    return row


#: (column, field, width, format); each encoding shows the columns it has a number for
_COLS = {
    "constraints": ("constraints", 11, "{:d}"),
    "KiB": ("bytes", 8, "{:.0f}"),
    "s": ("seconds", 6, "{:.1f}"),
    "MiB": ("peak_mib", 5, "{:.0f}"),
    "lat ms": ("latency_ms", 6, "{:.2f}"),
}
_GROUPS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("component_stn", "component STNs", ("constraints", "KiB", "s", "MiB", "lat ms")),
    ("trie", "trie (ICA-MAP)", ("constraints", "KiB", "s", "MiB", "lat ms")),
    ("labels", "labels", ("constraints", "KiB", "s")),
    ("diagram", "diagram", ("constraints", "KiB", "s", "MiB")),
)


def _value(enc: Mapping[str, Any], col: str) -> str:
    key, width, fmt = _COLS[col]
    v = enc.get(key)
    if v is not None and key == "bytes":
        v = v / 1024
    return ("-" if v is None else fmt.format(v)).rjust(width)


def format_scenarios(rows: Sequence[Mapping[str, Any]]) -> str:
    """The rows as one fixed-width table: per encoding constraints stored (S included), KiB,
    seconds to build, peak MiB and first-event latency ("-" where not measured)."""
    skips = [len(r[key]["skipped"]) for r in rows for key, _, _ in _GROUPS if "skipped" in r[key]]
    widths = []
    for _, title, cols in _GROUPS:
        natural = sum(_COLS[c][1] + 1 for c in cols) - 1
        widths.append(max(natural, len(title), *skips))
    name_w = max([4, *(len(r["plan"]) for r in rows)])
    lead = " " * (name_w + 12)
    top = lead + " | ".join(title.center(w) for (_, title, _), w in zip(_GROUPS, widths, strict=True))
    sub = f"{'plan':<{name_w}} {'components':>10} " + " | ".join(
        " ".join(c.rjust(_COLS[c][1]) for c in cols).rjust(w) for (_, _, cols), w in zip(_GROUPS, widths, strict=True)
    )
    lines = [top, sub, "-" * len(sub)]
    for r in rows:
        cells = []
        for (key, _, cols), w in zip(_GROUPS, widths, strict=True):
            enc = r[key]
            cells.append(enc["skipped"].ljust(w) if "skipped" in enc else " ".join(_value(enc, c) for c in cols).rjust(w))
        lines.append(f"{r['plan']:<{name_w}} {r['components']:>10} " + " | ".join(cells))
    return "\n".join(lines)


def notes(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """What the table's cells rest on, a line per plan: how the component STNs were counted, the
    check against the materialized ones, the budgets that skipped a cell, the simulated run."""
    out = []
    for r in rows:
        stn, dg = r["component_stn"], r["diagram"]
        classes = "; ".join(", ".join(c) for c in stn["classes"]) or "none"
        line = (
            f"{r['plan']}: component STNs counted over {stn['counted_networks']} networks, one per orbit of "
            f"{stn['symmetry']} (interchangeable: {classes}; {stn['renamed']} orbits with a rigid pair counted "
            f"member by member), in {stn['count_seconds']:.1f} s"
        )
        if "constraints_materialized" in stn:
            same = "equal" if stn["constraints_materialized"] == stn["constraints"] else "DIFFERENT"
            line += f"; materialized {stn['constraints_materialized']} ({same})"
        line += f"; diagram {dg['nodes']} nodes, {dg['arcs']} arcs"
        for key in ("trie", "labels"):
            if "skipped" in r[key]:
                line += f"; {key} {r[key]['skipped']} ({r[key]['option']} {r[key]['budget']})"
        if "prepared_ms" in r["trie"]:
            line += (
                f"; first event with its state prepared before the epoch (Dispatcher.prepare): trie "
                f"{r['trie']['prepared_ms']:.2f} ms, component STNs {stn['prepared_ms']:.2f} ms"
            )
        if "run" in r:
            run = r["run"]
            line += f"; simulated run {'completed' if run['completed'] else 'NOT completed'}, per event p50 {run['ms_p50']:.2f} ms, max {run['ms_max']:.2f} ms"
        out.append(line)
    return out
