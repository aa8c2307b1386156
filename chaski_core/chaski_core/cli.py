"""The ``chaski`` command line.

Exit codes: 0 success, 1 infeasible plan, 2 malformed input or usage error.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

from . import scenarios
from .baseline import component_stns
from .compile import CompiledPlan, ica_map, load_compiled, plan_hash
from .diagram import DIAGRAM_FORMAT, Diagram, decision_diagram, load_diagram
from .dispatch import TIME_EPS, CandidateTable
from .dispatch.grow import Growth
from .errors import ChaskiError, InfeasiblePlanError, PlanError, TraceError
from .hull import HullQuery
from .labels import component_stn_bytes, label_plan, trie_bytes
from .plan import Plan, load_plan
from .sample import sampled_components
from .scenarios import LABEL_BUDGET, TRIE_BUDGET
from .sim import ROBOT_TIMINGS, SimConfig, simulate
from .trace import Trace, check_trace, load_trace, replay, trace_to_dict

__all__ = ["main"]

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT, EXIT_REJECTED = 0, 1, 2, 3
EXIT_FAILED = 1


@contextmanager
def _progress(total: int, desc: str, stream: TextIO) -> Iterator[Callable[[float], None] | None]:
    """A progress bar on ``stream`` when it is a terminal; otherwise no callback at all."""
    if not stream.isatty() or total < 2:
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=total, desc=desc, file=stream, unit="asg", leave=False, mininterval=0.2) as bar:

        def step(k: float) -> None:
            bar.update(k)

        yield step


def _cmd_compile(args: argparse.Namespace) -> int:
    plan = load_plan(args.plan)
    if args.diagram:
        return _compile_diagram(plan, args)
    with _progress(plan.assignment_count(), "ICA-MAP", sys.stderr) as cb:
        compiled = ica_map(plan, progress=cb)
    with _progress(sum(len(a.options) for a in plan.activities[:1]) or 1, "component STNs", sys.stderr) as cb:
        baseline = component_stns(plan, progress=cb)
    labeled = None
    if not args.no_labels:
        with _progress(compiled.components_feasible, "labels", sys.stderr) as cb:
            labeled = label_plan(compiled, progress=cb)
    if args.output:
        compiled.save(args.output)
    dg = _checked_diagram(plan, compiled.components_feasible)
    st = compiled.stats
    stn_bytes = component_stn_bytes(baseline.constraints, baseline.components_feasible)
    summary: dict[str, Any] = {
        "plan": plan.name,
        "agents": len(plan.agents),
        "activities": len(plan.activities),
        "events": len(plan.events),
        "assignments_total": st.assignments_total,
        "assignments_feasible": st.assignments_feasible,
        "components_feasible": st.components_feasible,
        "constraints_s": len(compiled.s),
        "constraints_compact": compiled.constraints_compact,
        "constraints_component_stn": baseline.constraints,
        "bytes_compact": trie_bytes(compiled),
        "bytes_component_stn": stn_bytes,
        "compile_seconds": round(st.seconds, 6),
        "component_stn_seconds": round(baseline.seconds, 6),
        "content_hash": compiled.content_hash,
        **dg,
    }
    if labeled is not None:
        summary.update(labeled.summary())
        summary["labels_seconds"] = round(labeled.seconds, 6)
    if args.output:
        summary["output"] = args.output
    if args.json:
        print(json.dumps(summary))
    else:
        ratio = baseline.constraints / max(1, compiled.constraints_compact)
        print(f"plan {plan.name!r}: {len(plan.agents)} agents, {len(plan.activities)} activities, {len(plan.events)} events")
        print(f"  task assignments: {st.assignments_feasible} feasible of {st.assignments_total}")
        print(f"  component STNs (assignment + synchronization): {st.components_feasible} feasible")
        print(
            f"  constraints: compact {compiled.constraints_compact} (|S| = {len(compiled.s)}), "
            f"component STNs {baseline.constraints} ({ratio:.1f}x)"
        )
        print(f"  bytes: compact {trie_bytes(compiled)}, component STNs {stn_bytes}")
        print(
            f"  decision diagram: {dg['constraints_diagram']} constraints ({baseline.constraints / dg['constraints_diagram']:.1f}x fewer), "
            f"{dg['bytes_diagram']} bytes ({stn_bytes / dg['bytes_diagram']:.1f}x fewer than the component STNs), "
            f"{dg['diagram_nodes']} nodes, {dg['diagram_arcs']} arcs"
        )
        if labeled is not None:
            print(
                f"  labeled: {labeled.constraints_labeled} constraints ({labeled.distinct} distinct derived, "
                f"{labeled.conjunctions} labeled, {labeled.literal_count} literals), {labeled.bytes} bytes "
                f"({baseline.constraints / max(1, labeled.constraints_labeled):.1f}x fewer constraints, "
                f"{stn_bytes / max(1, labeled.bytes):.1f}x fewer bytes than the component STNs)"
            )
        print(f"  compile: ICA-MAP {st.seconds:.3f} s, component STNs {baseline.seconds:.3f} s", end="")
        print(f", labels {labeled.seconds:.3f} s" if labeled is not None else "")
        if args.output:
            print(f"  wrote {args.output} ({compiled.content_hash})")
    return EXIT_OK


def _diagram_counts(dg: Diagram) -> dict[str, Any]:
    """The decision diagram's counts for ``compile --json`` (constraints: S plus those its arcs add)."""
    st = dg.stats
    return {
        "constraints_diagram": dg.constraints,
        "bytes_diagram": dg.bytes,
        "diagram_nodes": st.nodes,
        "diagram_arcs": st.arcs,
        "diagram_records": st.records,
        "diagram_seconds": round(st.seconds, 6),
    }


def _checked_diagram(plan: Plan, components: int) -> dict[str, Any]:
    """:func:`_diagram_counts` of the plan's diagram, after checking it counts the trie's components."""
    dg = decision_diagram(plan)
    if dg.components_feasible != components:
        raise ChaskiError(
            f"internal: {plan.name}: the decision diagram counts {dg.components_feasible} components, ICA-MAP {components}"
        )
    return _diagram_counts(dg)


def _compile_diagram(plan: Plan, args: argparse.Namespace) -> int:
    """``compile --diagram``: the counts from the decision diagram alone (no trie, no component STNs)."""
    dg = decision_diagram(plan)
    if args.output:
        dg.save(args.output)
    st = dg.stats
    summary: dict[str, Any] = {
        "plan": plan.name,
        "agents": len(plan.agents),
        "activities": len(plan.activities),
        "events": len(plan.events),
        "assignments_total": plan.assignment_count(),
        "assignments_feasible": dg.assignments_feasible,
        "components_feasible": dg.components_feasible,
        "constraints_s": len(dg.s),
        **_diagram_counts(dg),
    }
    if args.output:
        summary["output"] = args.output
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"plan {plan.name!r}: {len(plan.agents)} agents, {len(plan.activities)} activities, {len(plan.events)} events")
        print(f"  task assignments: {dg.assignments_feasible} feasible of {plan.assignment_count()}")
        print(f"  component STNs (assignment + synchronization): {dg.components_feasible} feasible")
        print(
            f"  decision diagram: {st.nodes} nodes, {st.arcs} arcs, {dg.constraints} constraints "
            f"(|S| = {len(dg.s)}, {st.records} on arcs), {dg.bytes} bytes, {st.seconds:.3f} s"
        )
        if args.output:
            print(f"  wrote {args.output} ({DIAGRAM_FORMAT})")
    return EXIT_OK


def _compiled(plan: Plan, path: str | None) -> CompiledPlan:
    """The plan compiled now, or read from ``path`` after checking it is this very plan."""
    if path is not None:
        compiled = load_compiled(path)
        if plan_hash(compiled.plan) != plan_hash(plan):
            raise ChaskiError(f"{path} was compiled from another plan than {plan.source}")
        return compiled
    with _progress(plan.assignment_count(), "ICA-MAP", sys.stderr) as cb:
        return ica_map(plan, progress=cb)


def _diagram(plan: Plan, path: str | None) -> Diagram:
    """The plan's decision diagram built now, or read from ``path`` after checking it is this very plan."""
    if path is None:
        return decision_diagram(plan)
    dg = load_diagram(path)
    if plan_hash(dg.plan) != plan_hash(plan):
        raise ChaskiError(f"{path} was written for another plan than {plan.source}")
    return dg


def _lose(text: str | None, plan: Plan) -> tuple[str, str] | None:
    if text is None:
        return None
    agent, sep, event = text.partition("@")
    if not sep or agent not in plan.agents or event not in plan.index:
        raise ChaskiError(f"--lose {text!r}: need AGENT@EVENT with an agent of {list(plan.agents)} and one of the plan's events")
    return agent, event


def _stall(text: str | None, plan: Plan) -> tuple[tuple[str, ...], float, float] | None:
    """``--stall AGENTS@FROM+SECONDS`` (agents comma-separated) as SimConfig.stall."""
    if text is None:
        return None
    who, sep, span = text.partition("@")
    start, plus, length = span.partition("+")
    agents = tuple(a for a in who.split(",") if a)
    try:
        t0, dt = float(start), float(length)
    except ValueError:
        t0 = dt = math.nan
    if not sep or not plus or not agents or any(a not in plan.agents for a in agents) or not (math.isfinite(t0) and dt > 0):
        raise ChaskiError(
            f"--stall {text!r}: need AGENTS@FROM+SECONDS, e.g. left,right@4.5+2, with agents of {list(plan.agents)}"
        )
    return agents, t0, dt


def _cmd_simulate(args: argparse.Namespace) -> int:
    plan = load_plan(args.plan)
    for name, value in (("--delay-ms", args.delay_ms), ("--jitter-ms", args.jitter_ms)):
        if value < 0 or not math.isfinite(value):
            raise ChaskiError(f"{name} must be a non-negative number")
    if not 0 <= args.duplicate <= 1:
        raise ChaskiError("--duplicate is a probability in [0, 1]")
    if not args.loss_timeout > 0 or not math.isfinite(args.loss_timeout):
        raise ChaskiError("--loss-timeout must be a positive number of seconds")
    config = SimConfig(
        seed=args.seed,
        delay=args.delay_ms / 1000,
        jitter=args.jitter_ms / 1000,
        duplicate=args.duplicate,
        settle=None if args.settle_ms is None else args.settle_ms / 1000,
        lose=_lose(args.lose, plan),
        robot_timing=args.robot_timing,
        stall=_stall(args.stall, plan),
        loss_timeout=args.loss_timeout,
        grow=None if args.grow is None else Growth(args.grow, args.grow_lead, args.grow_seed, args.grow_witnesses),
    )
    if args.grow is not None and args.candidates is None:
        raise ChaskiError("--grow tops up drawn candidates: give --candidates N too")
    of = ""
    comps = None
    if args.candidates is not None:
        dg = _diagram(plan, args.compiled)
        comps = sampled_components(dg, args.candidates)
        table = CandidateTable.from_components(comps)
        of = f" of {dg.components_feasible} (drawn from the decision diagram: sound, not maximally flexible)"
        if args.grow is not None:
            of = f" of {dg.components_feasible} (drawn from the decision diagram, {args.grow} more drawn after each instant)"
    else:
        table = CandidateTable.from_compiled(_compiled(plan, args.compiled))
    result = simulate(table, config, comps)
    if args.json:
        print(json.dumps(trace_to_dict(result.trace, **result.extras())))
    else:
        print(
            f"plan {plan.name!r}: {table.K} candidates{of}; seed {args.seed}, delay {args.delay_ms:g} ms, "
            f"jitter {args.jitter_ms:g} ms, settle {config.settle_interval * 1000:g} ms"
        )
        for t, line in result.timeline:
            print(f"  {t:9.3f}  {line}")
        for agent, lines in result.logs.items():
            for line in lines:
                print(f"  [{agent}] {line}")
        lat = sorted(result.latency.values())
        if lat:
            print(f"  dispatch work per executed event: p50 {1000 * lat[len(lat) // 2]:.3f} ms, max {1000 * lat[-1]:.3f} ms")
        for agent, g in result.growth.items():
            built = sorted(g.build_seconds)
            cost = (
                f"; builds {len(built)}, median {1000 * built[len(built) // 2]:.1f} ms, max {1000 * built[-1]:.1f} ms"
                if built
                else ""
            )
            print(
                f"  [{agent}] grew {g.switches} times, {g.added} candidates added; {g.nothing_new} growth points with nothing new,"
                f" {g.abandoned} switches abandoned, {g.late_builds} built late"
                + (f", {g.failed_jobs} builds failed (see the log)" if g.failed_jobs else "")
                + cost
            )
        agree = "all agents hold the same history" if result.agents_agree else "AGENTS DISAGREE"
        print(f"{'completed' if result.completed else 'FAILED: ' + str(result.reason)} ({agree})")
    return EXIT_OK if result.completed and result.agents_agree else EXIT_FAILED


def _cmd_replay(args: argparse.Namespace) -> int:
    plan = load_plan(args.plan)
    trace = load_trace(args.trace)
    if args.candidates is not None:
        table = CandidateTable.from_components(sampled_components(_diagram(plan, args.compiled), args.candidates))
    else:
        table = CandidateTable.from_compiled(_compiled(plan, args.compiled))
    result = replay(table, trace)
    plan_allows: bool | None = None
    if not result.accepted and args.candidates is not None and result.event is not None and result.event in trace.events:
        plan_allows, why = _plan_allows(plan, trace, result.event)
        result = type(result)(False, result.event, f"{result.reason}; {why}")
    if args.json:
        print(json.dumps({**result.to_json(), **({} if plan_allows is None else {"plan_allows": plan_allows})}))
    elif result.accepted:
        print(f"accepted: every execution of {args.trace} is one the dispatchers allow")
    else:
        print(f"rejected at {result.event}: {result.reason}")
    return EXIT_OK if result.accepted else EXIT_REJECTED


def _plan_allows(plan: Plan, trace: Trace, event: str) -> tuple[bool, str]:
    """Whether some feasible component, not only a drawn one, allows the refused execution, after
    the trace's earlier events (chaski_core.hull), and the words saying so."""
    t, who = trace.events[event]
    before = {e: (at, by) for e, (at, by) in trace.events.items() if at < t - TIME_EPS}
    lo, hi = HullQuery(plan, before).window(event)
    found = HullQuery(plan, {**before, event: (t, who)}).a_component()
    if found is not None:
        orders = found[1]
        one = "; ".join(f"{g} does {', '.join(o)}" for g, o in orders.items() if o)
        return True, (
            f"the plan itself allows it (over every component, after the events before it, {event} may happen in "
            f"[{lo:g}, {hi:g}]; one that allows it: {one}): the drawn candidates do not; draw more (--candidates)"
        )
    return False, f"no component of the plan allows it either (its window over every component: [{lo:g}, {hi:g}])"


def _cmd_windows(args: argparse.Namespace) -> int:
    plan = load_plan(args.plan)
    history: dict[str, tuple[float, str | None]] = {}
    if args.trace is not None:
        trace = load_trace(args.trace)
        unknown = [e for e in trace.events if e not in plan.index]
        if unknown:
            raise TraceError(f"{args.trace}: events not in plan {plan.name!r}: {', '.join(unknown)}")
        until = math.inf if args.until is None else args.until
        history = {e: (t, who) for e, (t, who) in trace.events.items() if t <= until + TIME_EPS}
    elif args.until is not None:
        raise ChaskiError("--until reads a trace: give one")
    q = HullQuery(plan, history)
    left = q.any_component()
    windows = {e: q.window(e) for e in plan.events if e not in history} if left else {}
    if args.json:
        print(
            json.dumps(
                {
                    "plan": plan.name,
                    "executed": len(history),
                    "consistent": left,
                    "windows": {e: [_finite(lo), _finite(hi)] for e, (lo, hi) in windows.items()},
                }
            )
        )
    elif not left:
        print(f"no feasible component of {plan.name!r} agrees with the {len(history)} events executed")
    else:
        print(
            f"plan {plan.name!r}: {len(history)} events executed; the exact window of each other event over "
            "every feasible component that agrees with them:"
        )
        width = max((len(e) for e in windows), default=0)
        for e, (lo, hi) in windows.items():
            print(f"  {e:<{width}}  [{lo:.3f}, {hi:.3f}]")
    return EXIT_OK if left else EXIT_REJECTED


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _cmd_check(args: argparse.Namespace) -> int:
    plan = load_plan(args.plan)
    trace = load_trace(args.trace)
    violations = check_trace(plan, trace)
    if args.json:
        print(json.dumps({"valid": not violations, "violations": violations}))
    elif violations:
        print(f"invalid: {len(violations)} violation(s)")
        for v in violations:
            print(f"  - {v}")
    else:
        print(f"valid: {args.trace} is an execution of {plan.name!r}")
    return EXIT_OK if not violations else EXIT_REJECTED


def _cmd_bench(args: argparse.Namespace) -> int:
    from . import bench

    if args.sizes is None:  # whole plans alone unless sizes are asked for too
        args.sizes = [] if args.scenario else [8, 12, 16]
    if args.trie_budget < 0 or args.label_budget < 0:
        raise ChaskiError("need --trie-budget >= 0 and --label-budget >= 0")
    if args.plans < 1 or any(n < 1 for n in args.sizes) or any(not 1 <= a <= len(bench.AGENT_NAMES) for a in args.agents):
        raise ChaskiError(f"need --plans >= 1, sizes >= 1 and 1 <= agents <= {len(bench.AGENT_NAMES)}")
    rows: list[dict[str, Any]] = []
    measures: list[dict[str, Any]] = []
    result: dict[str, Any] = {"machine": bench.machine(), "rows": rows}  # the commit that started
    for agents in args.agents:
        for n in args.sizes:
            with _progress(args.max_draws, f"draw n={n} agents={agents}", sys.stderr) as cb:
                found, drawn = bench.draw_plans(n, agents, args.plans, args.max_draws, progress=cb, beyond=args.beyond)
            for cat, plans in found.items():
                got = []
                with _progress(len(plans), f"measure n={n} {cat}", sys.stderr) as cb:
                    for seed, plan in plans:
                        m = bench.measure_plan(plan, seed, memory=not args.no_memory)
                        got.append(m)
                        measures.append({"category": cat, **vars(m)})
                        if cb:
                            cb(1)
                rows.append(bench.summarize(n, agents, cat, got, drawn))
            print(
                f"n={n} agents={agents}: drew {drawn} plans: " + ", ".join(f"{c} {len(v)}" for c, v in found.items()),
                file=sys.stderr,
            )
            _write_bench(args, result, measures)  # what is done so far survives a long run cut short
    if rows or not args.scenario:
        print(bench.format_table(rows))
    if args.scenario:
        done: list[dict[str, Any]] = result.setdefault("scenarios", [])
        for path in args.scenario:
            done.append(
                scenarios.scenario(
                    load_plan(path), trie_budget=args.trie_budget, label_budget=args.label_budget, memory=not args.no_memory
                )
            )
            print(f"measured {path}", file=sys.stderr)
            _write_bench(args, result, measures)
        print(scenarios.format_scenarios(done))
        for line in scenarios.notes(done):
            print(line)
    _write_bench(args, result, measures)
    if args.plots:
        for png in bench.plot(rows, Path(args.plots)):
            print(f"wrote {png}", file=sys.stderr)
    return EXIT_OK


def _write_bench(args: argparse.Namespace, result: dict[str, Any], measures: list[dict[str, Any]]) -> None:
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({**result, "plans": measures}, indent=1))
    if args.csv:
        import csv

        Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
        with open(args.csv, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["n", "agents", "category", "plans", "drawn", "metric", "mean", "sd", "p50", "p99"])
            for r in result["rows"]:
                for key, val in r.items():
                    if isinstance(val, dict):
                        writer.writerow([r["n"], r["agents"], r["category"], r["plans"], r["drawn"], key, *val.values()])


def _parser() -> argparse.ArgumentParser:
    from importlib.metadata import entry_points

    extra = sorted({ep.name for ep in entry_points(group="chaski.verbs")})
    p = argparse.ArgumentParser(
        prog="chaski",
        description="Chaski: multi-agent plan executive (Shah, Conrad, Williams 2009)",
        epilog=("verbs of installed packages: " + ", ".join(extra) + " (chaski VERB --help)") if extra else None,
    )
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compile", help="compile a plan with ICA-MAP and compare with the component-STN baseline")
    c.add_argument("plan", help="a chaski-plan/1 file (YAML or JSON)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument(
        "-o",
        "--output",
        help="write the compiled plan (chaski-compiled/2 JSON) here; with --diagram, the diagram (chaski-diagram/1)",
    )
    c.add_argument("--no-labels", action="store_true", help="skip labeling the derived constraints (chaski_core.labels)")
    c.add_argument(
        "--diagram",
        action="store_true",
        help="only build the decision diagram, ICA-MAP's search memoized (chaski_core.diagram): its counts, "
        "and with -o the diagram file; no trie, no baseline",
    )
    c.set_defaults(func=_cmd_compile)
    m = sub.add_parser("simulate", help="dispatch a plan with one dispatcher per agent on a simulated clock and network")
    m.add_argument("plan")
    m.add_argument("--seed", type=int, default=0, help="seeds the network and the robots (default 0)")
    m.add_argument("--delay-ms", type=float, default=5.0, help="one-way message delay (default 5)")
    m.add_argument("--jitter-ms", type=float, default=0.0, help="extra uniform random delay per message (default 0)")
    m.add_argument("--duplicate", type=float, default=0.0, help="probability that a message is delivered twice")
    m.add_argument("--settle-ms", type=float, default=None, help="claim settle interval D (default delay + jitter + 10)")
    m.add_argument(
        "--robot-timing",
        choices=ROBOT_TIMINGS,
        default="uniform",
        help="where robots finish in their commanded window: uniform (default), low end, high end, or a random end",
    )
    m.add_argument("--lose", metavar="AGENT@EVENT", help="silence AGENT right after it executes EVENT")
    m.add_argument(
        "--stall",
        metavar="AGENTS@FROM+SECONDS",
        help="pause these agents (comma-separated) for SECONDS from plan time FROM, as a machine that stops and goes on",
    )
    m.add_argument("--loss-timeout", type=float, default=2.0, help="silence after which a peer is claimed lost (default 2 s)")
    m.add_argument(
        "--candidates",
        type=int,
        metavar="N",
        help="dispatch on N components spread over the decision diagram instead of all (chaski_core.sample): "
        "plans with millions of components run, less flexibly",
    )
    m.add_argument(
        "--grow",
        type=int,
        metavar="M",
        help="with --candidates: after each execution instant draw M more components that agree with the history and "
        "hand over to a dispatcher on the grown table, every agent alike (chaski_core.dispatch.grow)",
    )
    m.add_argument(
        "--grow-lead",
        type=float,
        default=0.5,
        metavar="SECONDS",
        help="from a growth point to the switch onto the grown table, the time its build has (default 0.5)",
    )
    m.add_argument(
        "--grow-seed", type=int, default=0, help="seeds the draws after each instant (default 0; alike at every agent)"
    )
    m.add_argument(
        "--grow-witnesses",
        action="store_true",
        help="also grow with a witness of each pending event's exact earliest and latest time the kept and drawn miss",
    )
    m.add_argument("--json", action="store_true", help="print the chaski-trace/1 document")
    m.add_argument(
        "--compiled",
        metavar="FILE",
        help="use this chaski-compiled/2 file instead of compiling (with --candidates: a chaski-diagram/1 file)",
    )
    m.set_defaults(func=_cmd_simulate)
    r = sub.add_parser("replay", help="feed a trace's executions to the dispatchers; exit 3 if one is refused")
    r.add_argument("plan")
    r.add_argument("trace")
    r.add_argument("--json", action="store_true")
    r.add_argument(
        "--compiled",
        metavar="FILE",
        help="use this chaski-compiled/2 file instead of compiling (with --candidates: a chaski-diagram/1 file)",
    )
    r.add_argument(
        "--candidates",
        type=int,
        metavar="N",
        help="replay on the N components simulate --candidates N draws; a refusal says whether the plan itself allows it",
    )
    r.set_defaults(func=_cmd_replay)
    w = sub.add_parser(
        "windows",
        help="each event's exact window over every feasible component, after a trace's events (chaski_core.hull)",
    )
    w.add_argument("plan")
    w.add_argument("trace", nargs="?", help="a chaski-trace/1 file: its events are the history (none if left out)")
    w.add_argument("--until", type=float, metavar="T", help="only the trace's events up to plan time T")
    w.add_argument("--json", action="store_true")
    w.set_defaults(func=_cmd_windows)
    k = sub.add_parser("check", help="check a trace against the plan's semantics; exit 3 if invalid")
    k.add_argument("plan")
    k.add_argument("trace")
    k.add_argument("--json", action="store_true")
    k.set_defaults(func=_cmd_check)
    b = sub.add_parser("bench", help="the paper's Fig. 6 and Fig. 9: compact encoding against component STNs")
    b.add_argument(
        "--sizes", type=int, nargs="+", default=None, help="numbers of activities (default 8 12 16; none with --scenario)"
    )
    b.add_argument("--plans", type=int, default=30, help="plans per size and category (default 30)")
    b.add_argument("--agents", type=int, nargs="+", default=[2], help="agent counts (default 2)")
    b.add_argument("--max-draws", type=int, default=400, help="give up a size after this many random plans (default 400)")
    b.add_argument(
        "--scenario",
        nargs="*",
        default=[],
        metavar="PLAN",
        help="measure these whole plans: component STNs, trie, labels and decision diagram, a row each",
    )
    b.add_argument(
        "--trie-budget",
        type=int,
        default=TRIE_BUDGET,
        metavar="COMPONENTS",
        help=f"--scenario: build the trie only for plans with at most this many components (default {TRIE_BUDGET})",
    )
    b.add_argument(
        "--label-budget",
        type=int,
        default=LABEL_BUDGET,
        metavar="COMPONENTS",
        help=f"--scenario: label, build dispatch tables (latency) and component STNs, simulate up to this many (default {LABEL_BUDGET})",
    )
    b.add_argument("--no-memory", action="store_true", help="skip the (slower) peak-memory pass")
    b.add_argument("--beyond", action="store_true", help='also sort plans with 5,001-20,000 components into a "beyond" category')
    b.add_argument("--json", metavar="OUT", help="write {machine, rows, plans} here")
    b.add_argument("--csv", metavar="OUT", help="write the rows as CSV here")
    b.add_argument("--plots", metavar="DIR", help="write PNG plots shaped like Fig. 6 and Fig. 9 here")
    b.set_defaults(func=_cmd_bench)
    return p


def _verb(argv: Sequence[str]) -> Callable[[list[str]], int] | None:
    """An extra verb (``chaski agent``, ``chaski sim``...) that another package registers in the
    ``chaski.verbs`` entry point group, as ros2cli's verbs join ``ros2``; the core never imports them."""
    from importlib.metadata import entry_points

    if not argv or argv[0].startswith("-"):
        return None
    found = [ep for ep in entry_points(group="chaski.verbs") if ep.name == argv[0]]
    return found[0].load() if found else None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser()
    builtin = {"compile", "simulate", "replay", "check", "bench"}
    verb = None if argv[:1] and argv[0] in builtin else _verb(argv)
    if verb is not None:
        return int(verb(argv[1:]))
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except PlanError as exc:
        if getattr(args, "json", False):
            print(json.dumps({"error": "malformed plan", "issues": [str(i) for i in exc.issues], "file": exc.source}))
        print(f"chaski: malformed plan\n{exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except InfeasiblePlanError as exc:
        extra: dict[str, Any] = {}
        if exc.cycle is not None:
            extra["cycle"] = exc.cycle.events
            extra["constraints"] = list(dict.fromkeys(exc.cycle.reasons))
        if getattr(args, "json", False):
            print(json.dumps({"feasible": False, "reason": exc.reason, **extra}))
        print(f"chaski: {exc}", file=sys.stderr)
        return EXIT_INFEASIBLE
    except TraceError as exc:
        if getattr(args, "json", False):
            print(json.dumps({"error": "malformed trace", "reason": str(exc)}))
        print(f"chaski: malformed trace: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ChaskiError as exc:
        print(f"chaski: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        # a plan whose components outgrow the memory at hand (ulimit -v, or the machine's)
        print(f"chaski: out of memory in {args.command} (the plan has more components than fit)", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("chaski: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (``chaski simulate ... | head``): say nothing more, as a Unix tool does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
