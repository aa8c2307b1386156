"""Benchmarks: the paper's Fig. 6 (space) and Fig. 9 (first-event latency), side by side with the
component-STN baseline, measured in one process and one run.

Random structured plans follow the paper's Empirical Validation of ICA-MAP: n activities; each
activity's duration is one interval per agent, non-overlapping, upper bounds at most 10; the
activities are laid on a timeline (overlapping ones concurrent) and neighbours are tied by
simple interval constraints whose values are locally consistent with that layout, so plans flow
left to right; about 3n constraints. Plans are sorted into the paper's categories by their
number of feasible component STNs.
"""

from __future__ import annotations

import math
import platform
import random
import statistics
import time
import tracemalloc
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .baseline import ComponentSTNSet, component_stns
from .compile import CompiledPlan, TooManyComponents, ica_map
from .diagram import decision_diagram
from .dispatch import CandidateTable, Dispatcher, Output
from .errors import InfeasiblePlanError
from .labels import component_stn_bytes, label_plan, trie_bytes
from .plan import Plan, parse_plan
from .protocol import Claim

__all__ = [
    "BEYOND",
    "CATEGORIES",
    "category_of",
    "random_plan",
    "first_decision_latency",
    "first_event_latency",
    "prepared_epoch_latency",
    "traced_peak_mib",
    "PlanMeasure",
    "measure_plan",
    "summarize",
    "machine",
]

#: The paper's categories by number of feasible component STNs (Figs. 6 and 9).
CATEGORIES = (("tight", 1, 500), ("moderate", 501, 1500), ("loose", 1501, 5000))
#: Beyond the paper's loosest plans (``chaski bench --beyond``): what larger plans mostly are.
BEYOND = ("beyond", 5001, 20000)
AGENT_NAMES = ("left", "right", "third", "fourth", "fifth", "sixth")


def category_of(components: int, beyond: bool = False) -> str | None:
    """The paper's category of a plan with this many feasible components (None beyond 5000,
    unless ``beyond`` admits the extra category up to 20000)."""
    for name, lo, hi in (*CATEGORIES, BEYOND) if beyond else CATEGORIES:
        if lo <= components <= hi:
            return name
    return None


def random_plan(n: int, agents: int = 2, seed: int = 0, slack: float | None = None) -> dict[str, Any]:
    """A random structured multi-agent plan (chaski-plan/1 document), seeded.

    ``slack`` (seconds) is how far the neighbour constraints stray from the layout, the plan's
    looseness; by default it is drawn from the seed.
    """
    if not 1 <= agents <= len(AGENT_NAMES) or n < 1:
        raise ValueError(f"need n >= 1 and 1 <= agents <= {len(AGENT_NAMES)}")
    rng = random.Random(seed)
    names = list(AGENT_NAMES[:agents])
    # The paper's categories are absolute counts of components, and a plan with more activities
    # has exponentially more assignments: the looseness is drawn on a scale that shrinks with
    # n, so that every size lands plans in every category.
    drawn = rng.uniform(0.0, 5.0) * (8 / max(n, 8)) ** 3
    slack = drawn if slack is None else slack
    # Past 20 activities even no slack leaves more than 20,000 components (6 of 6 draws at
    # n = 24): the windows' allowance for the agent choice narrows too, from n = 21 on, so the
    # sizes up to 20 keep their plans.
    width = min(1.0, (20 / n) ** 4)
    grid = [x / 2 for x in range(1, 21)]  # 0.5 .. 10 s
    acts: list[dict[str, Any]] = []
    spans: list[tuple[float, float]] = []
    lane_end = [0.0] * agents  # lay activities as if spread over the agents' lanes
    for i in range(n):
        bounds = sorted(rng.sample(grid, 2 * agents))
        intervals = [(bounds[2 * k], bounds[2 * k + 1]) for k in range(agents)]
        rng.shuffle(intervals)
        options = {a: [lo, hi] for a, (lo, hi) in zip(names, intervals, strict=True)}
        nominal = statistics.fmean((lo + hi) / 2 for lo, hi in intervals)
        lane = min(range(agents), key=lambda k: lane_end[k])
        start = lane_end[lane] + rng.uniform(0, 2)
        lane_end[lane] = start + nominal
        acts.append({"id": f"A{i + 1}", "options": options})
        spans.append((start, start + nominal))
    order = sorted(range(n), key=lambda i: spans[i][0])
    constraints: list[dict[str, Any]] = []
    for pos, i in enumerate(order):
        for j in order[pos + 1 : pos + 1 + rng.choice([1, 2, 2, 3])]:
            (si, ei), (sj, _) = spans[i], spans[j]
            if sj >= ei and rng.random() < 0.5:  # j follows i on the layout: tie i's end to j's start
                gap, src = sj - ei, f"A{i + 1}.end"
            else:  # tie the starts; a negative minimum lets either go first
                gap, src = sj - si, f"A{i + 1}.start"
            lo = math.floor(2 * (gap - slack)) / 2
            hi = math.ceil(2 * (gap + slack + width * nominal_width(acts[j]))) / 2
            if src.endswith(".end"):
                lo = max(0.0, lo)
            constraints.append({"from": src, "to": f"A{j + 1}.start", "min": lo, "max": hi})
    makespan = max(e for _, e in spans)
    deadline = math.ceil(2 * makespan * rng.uniform(1.0, 1.6)) / 2
    constraints.append({"from": "s", "to": "e", "min": 0, "max": deadline})
    constraints += [{"from": f"A{i + 1}.end", "to": "e"} for i in range(n)]
    return {
        "format": "chaski-plan/1",
        "name": f"random-n{n}-a{agents}-s{seed}",
        "agents": names,
        "epoch": "s",
        "events": ["e"],
        "activities": acts,
        "constraints": constraints,
    }


def nominal_width(act: dict[str, Any]) -> float:
    """Spread of an activity's options: how much its agent choice moves what follows."""
    his = [hi for _, hi in act["options"].values()]
    los = [lo for lo, _ in act["options"].values()]
    return float(max(his) - min(los)) / 2


def _first_dispatcher(table: CandidateTable, cold: bool = False) -> tuple[Dispatcher, Claim]:
    """A dispatcher just started, every candidate alive, and the claim of the epoch at 0.

    With ``cold`` the epoch is propagated when it is granted, as the paper's dispatcher does,
    instead of taken from the state prepared for right after it (``ExecutionState.skip_prepared_epoch``;
    the real dispatcher does that work before the epoch: ``Dispatcher.prepare``).
    """
    agent = table.agents[0]
    # every candidate alive, as the paper measures: no move onto a smaller table (``reroot``)
    d = Dispatcher(table, agent, settle=0.01, reroot=0.0)
    d.start(-1.0)
    if cold:
        d.state.skip_prepared_epoch()
    return d, Claim(agent, table.plan_hash, 10**6, 0.0, (table.events[table.epoch],), (agent,))


def first_event_latency(table: CandidateTable, repeats: int = 5) -> float:
    """Seconds to execute the plan's first event (the epoch) while every candidate is alive.

    The paper's measure (Fig. 9): settling the claim, pruning, propagating its time through the
    network and gathering the enabled events with their windows (PRUNE-AND-UPDATE-ENABLED). The
    propagation is measured, not the copy of its result that ``Dispatcher.prepare`` makes before
    the epoch (that would time a copy: ``prepared_epoch_latency``). Median of ``repeats`` fresh
    dispatchers, so every run starts from the same state.
    """
    samples = []
    for _ in range(repeats):
        d, claim = _first_dispatcher(table, cold=True)
        t0 = time.perf_counter()
        d.claims._grant_or_reject(claim, Output())
        d.enabled_windows()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def prepared_epoch_latency(table: CandidateTable, repeats: int = 5) -> float:
    """Seconds the same first event takes when the dispatcher prepared the state after it before the
    epoch (``Dispatcher.prepare``), as every chaski dispatcher does: what a running node pays."""
    samples = []
    for _ in range(repeats):
        d, claim = _first_dispatcher(table)
        t0 = time.perf_counter()
        d.claims._grant_or_reject(claim, Output())
        d.enabled_windows()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def first_decision_latency(table: CandidateTable, repeats: int = 5) -> float:
    """Seconds the default policy then takes to choose what to claim (every option scored, with
    the settle-aware lookahead): not in the paper's measure, reported beside it."""
    samples = []
    for _ in range(repeats):
        d, claim = _first_dispatcher(table)
        d.claims._grant_or_reject(claim, Output())
        d.enabled_windows()
        t0 = time.perf_counter()
        d.options(0.0)
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


@dataclass
class PlanMeasure:
    """Everything measured for one plan, both encodings side by side."""

    n: int
    agents: int
    seed: int
    assignments: int
    components: int
    constraints_compact: int
    constraints_component_stn: int
    latency_compact_ms: float
    latency_component_stn_ms: float
    decision_compact_ms: float
    decision_component_stn_ms: float
    compile_seconds: float
    compile_component_stn_seconds: float
    constraints_labeled: int = 0
    bytes_compact: int = 0
    bytes_component_stn: int = 0
    bytes_labeled: int = 0
    label_seconds: float = math.nan
    constraints_diagram: int = 0
    bytes_diagram: int = 0
    diagram_seconds: float = math.nan
    peak_mib: float = math.nan
    peak_component_stn_mib: float = math.nan
    extra: dict[str, Any] = field(default_factory=dict)


def traced_peak_mib(fn: Callable[[], object]) -> float:
    """MiB allocated at the peak of a fresh run of ``fn`` (tracemalloc: Python and numpy heap)."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def measure_plan(plan: Plan, seed: int = 0, memory: bool = True, repeats: int = 5) -> PlanMeasure:
    """Compile ``plan`` both ways and measure space, first-event latency, time and peak memory;
    label the trie's constraints (``chaski_core.labels``) and build the decision diagram
    (``chaski_core.diagram``), checked to count the trie's components, for the other encodings' space."""
    t0 = time.perf_counter()
    compiled: CompiledPlan = ica_map(plan)
    t_compact = time.perf_counter() - t0
    t0 = time.perf_counter()
    dg = decision_diagram(plan)
    t_dg = time.perf_counter() - t0
    if dg.components_feasible != compiled.components_feasible:
        raise InfeasiblePlanError(
            f"internal: {plan.name}: the decision diagram counts {dg.components_feasible} components, ICA-MAP {compiled.components_feasible}"
        )
    labeled = label_plan(compiled)
    t0 = time.perf_counter()
    comps: ComponentSTNSet = component_stns(plan)
    t_comp = time.perf_counter() - t0
    compact, baseline = CandidateTable.from_compiled(compiled), CandidateTable.from_components(comps)
    lat_c, lat_b = first_event_latency(compact, repeats), first_event_latency(baseline, repeats)
    dec_c, dec_b = first_decision_latency(compact, repeats), first_decision_latency(baseline, repeats)
    m = PlanMeasure(
        n=len(plan.activities),
        agents=len(plan.agents),
        seed=seed,
        assignments=compiled.stats.assignments_feasible,
        components=compiled.components_feasible,
        constraints_compact=compiled.constraints_compact,
        constraints_component_stn=comps.constraints,
        latency_compact_ms=1000 * lat_c,
        latency_component_stn_ms=1000 * lat_b,
        decision_compact_ms=1000 * dec_c,
        decision_component_stn_ms=1000 * dec_b,
        compile_seconds=t_compact,
        compile_component_stn_seconds=t_comp,
        constraints_labeled=labeled.constraints_labeled,
        bytes_compact=trie_bytes(compiled),
        bytes_component_stn=component_stn_bytes(comps.constraints, comps.components_feasible),
        bytes_labeled=labeled.bytes,
        label_seconds=labeled.seconds,
        constraints_diagram=dg.constraints,
        bytes_diagram=dg.bytes,
        diagram_seconds=t_dg,
    )
    if memory:
        m.peak_mib = traced_peak_mib(lambda: ica_map(plan))
        m.peak_component_stn_mib = traced_peak_mib(lambda: component_stns(plan))
    return m


def draw_plans(
    n: int,
    agents: int,
    per_category: int,
    max_draws: int,
    first_seed: int = 0,
    progress: Callable[[int], None] | None = None,
    beyond: bool = False,
) -> tuple[dict[str, list[tuple[int, Plan]]], int]:
    """Draw seeded random plans until each category has ``per_category`` (or ``max_draws`` are spent)."""
    cats = (*CATEGORIES, BEYOND) if beyond else CATEGORIES
    found: dict[str, list[tuple[int, Plan]]] = {name: [] for name, _, _ in cats}
    drawn = 0
    seed = first_seed
    while drawn < max_draws and any(len(v) < per_category for v in found.values()):
        doc = random_plan(n, agents, seed)
        seed += 1
        drawn += 1
        if progress:
            progress(1)
        plan = parse_plan(doc, doc["name"])
        try:
            # proving a plan infeasible means exhausting the search: a budget of search nodes
            # (50 per component the loosest category admits) skips such plans, and the rare
            # feasible one that needs more, instead of spending minutes on one draw
            count = ica_map(plan, max_components=cats[-1][2], max_nodes=50 * cats[-1][2]).components_feasible
        except (InfeasiblePlanError, TooManyComponents):
            continue  # no category: infeasible, or looser than the loosest, or past the budget
        cat = category_of(count, beyond)
        if cat is not None and len(found[cat]) < per_category:
            found[cat].append((seed - 1, plan))
    return found, drawn


def _stats(xs: Sequence[float]) -> dict[str, float]:
    if not xs:
        return {"mean": math.nan, "sd": math.nan, "p50": math.nan, "p99": math.nan}
    arr = np.asarray(xs, dtype=float)
    return {
        "mean": float(arr.mean()),
        "sd": float(arr.std(ddof=1)) if arr.size > 1 else 0.0,
        "p50": float(np.percentile(arr, 50)),
        "p99": float(np.percentile(arr, 99)),
    }


METRICS = (
    "constraints_compact",
    "constraints_component_stn",
    "constraints_labeled",
    "bytes_compact",
    "bytes_component_stn",
    "bytes_labeled",
    "label_seconds",
    "constraints_diagram",
    "bytes_diagram",
    "diagram_seconds",
    "latency_compact_ms",
    "latency_component_stn_ms",
    "decision_compact_ms",
    "decision_component_stn_ms",
    "compile_seconds",
    "compile_component_stn_seconds",
    "peak_mib",
    "peak_component_stn_mib",
    "components",
)


def summarize(n: int, agents: int, category: str, measures: Sequence[PlanMeasure], drawn: int) -> dict[str, Any]:
    """One result row: per metric mean, sd, p50, p99, and the per-plan ratios baseline / compact
    (and baseline / labeled and baseline / diagram, constraints and bytes)."""
    row: dict[str, Any] = {"n": n, "agents": agents, "category": category, "plans": len(measures), "drawn": drawn}
    for key in METRICS:
        row[key] = _stats([getattr(m, key) for m in measures])
    row["ratio_constraints"] = _stats([m.constraints_component_stn / m.constraints_compact for m in measures])
    row["ratio_constraints_labeled"] = _stats([m.constraints_component_stn / m.constraints_labeled for m in measures])
    row["ratio_bytes_labeled"] = _stats([m.bytes_component_stn / m.bytes_labeled for m in measures])
    row["ratio_constraints_diagram"] = _stats([m.constraints_component_stn / m.constraints_diagram for m in measures])
    row["ratio_bytes_diagram"] = _stats([m.bytes_component_stn / m.bytes_diagram for m in measures])
    row["ratio_latency"] = _stats([m.latency_component_stn_ms / m.latency_compact_ms for m in measures])
    return row


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
        "date": time.strftime("%Y-%m-%d"),
        "commit": _commit(),
    }


def _commit() -> str:
    """The git commit of the code measured, when it runs from a checkout (else "unknown")."""
    import subprocess

    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except OSError:
        return "unknown"
    return out.stdout.strip() or "unknown"


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a fixed-width text table (means with sd, and median ratios baseline / compact,
    baseline / labeled and baseline / diagram, constraints and bytes)."""
    head = (
        f"{'n':>3} {'ag':>2} {'category':<9} {'plans':>5} {'drawn':>5} {'components':>10} "
        f"{'compact':>16} {'component STN':>18} {'x':>6} {'labeled':>14} {'x':>6} {'lab. KiB':>9} {'x':>6} "
        f"{'diagram':>14} {'x':>6} {'dg. KiB':>8} {'x':>6} {'lat compact ms':>15} {'lat comp-STN ms':>16} {'x':>6} "
        f"{'compile s':>10} {'p50 lat':>8} {'policy ms':>10}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        if not r["plans"]:
            lines.append(
                f"{r['n']:>3} {r['agents']:>2} {r['category']:<9} {0:>5} {r['drawn']:>5}   (no plan of this category drawn)"
            )
            continue

        def ms(key: str, digits: int = 0, r: dict[str, Any] = r) -> str:
            return f"{r[key]['mean']:.{digits}f}±{r[key]['sd']:.{digits}f}"

        lines.append(
            f"{r['n']:>3} {r['agents']:>2} {r['category']:<9} {r['plans']:>5} {r['drawn']:>5} {r['components']['mean']:>10.0f} "
            f"{ms('constraints_compact'):>16} {ms('constraints_component_stn'):>18} {r['ratio_constraints']['p50']:>6.1f} "
            f"{ms('constraints_labeled'):>14} {r['ratio_constraints_labeled']['p50']:>6.1f} "
            f"{r['bytes_labeled']['mean'] / 1024:>9.1f} {r['ratio_bytes_labeled']['p50']:>6.1f} "
            f"{ms('constraints_diagram'):>14} {r['ratio_constraints_diagram']['p50']:>6.1f} "
            f"{r['bytes_diagram']['mean'] / 1024:>8.1f} {r['ratio_bytes_diagram']['p50']:>6.1f} "
            f"{ms('latency_compact_ms', 3):>15} {ms('latency_component_stn_ms', 3):>16} {r['ratio_latency']['p50']:>6.1f} "
            f"{r['compile_seconds']['mean']:>10.2f} {r['latency_compact_ms']['p50']:>8.3f} {r['decision_compact_ms']['p50']:>10.3f}"
        )
    return "\n".join(lines)


def plot(rows: Sequence[dict[str, Any]], out_dir: Path) -> list[Path]:
    """PNG plots shaped like the paper's Fig. 6 (space) and Fig. 9 (first-event latency)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    cats = [c for c, _, _ in (*CATEGORIES, BEYOND) if any(r["category"] == c and r["plans"] for r in rows)]
    for fname, title, ylabel, keys in (
        (
            "fig6_constraints.png",
            "Space to represent the solution",
            "constraints",
            ("constraints_compact", "constraints_component_stn"),
        ),
        ("fig9_latency.png", "First-event execution latency", "ms", ("latency_compact_ms", "latency_component_stn_ms")),
    ):
        fig, ax = plt.subplots(figsize=(8, 4.5))
        groups = sorted({(r["n"], r["agents"]) for r in rows})
        width = 0.8 / max(1, 2 * len(groups))
        for gi, (n, agents) in enumerate(groups):
            for ki, key in enumerate(keys):
                xs, ys, es = [], [], []
                for ci, cat in enumerate(cats):
                    r = next(
                        (r for r in rows if r["n"] == n and r["agents"] == agents and r["category"] == cat and r["plans"]), None
                    )
                    if r is not None:
                        xs.append(ci + (2 * gi + ki) * width - 0.4 + width / 2)
                        ys.append(r[key]["mean"])
                        es.append(r[key]["sd"])
                label = f"{n} activities, {agents} agents, {'compact' if ki == 0 else 'component STN'}"
                ax.bar(xs, ys, width, yerr=es, label=label, hatch="" if ki == 0 else "//", alpha=0.85, capsize=2)
        spans = {name: f"{name} ({lo}-{hi})" for name, lo, hi in (*CATEGORIES, BEYOND)}
        ax.set_xticks(range(len(cats)), [spans[c] for c in cats])
        ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.set_title(title + ": compact encoding vs component STNs")
        ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        path = out_dir / fname
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
