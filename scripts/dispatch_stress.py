"""Does distributed dispatch complete every feasible plan, and is every completed run valid?

Seeded, so anyone can rerun it:

    nice .venv/bin/python scripts/dispatch_stress.py            # full: >= 5,000 runs, ~20 min on 2 cores
    nice .venv/bin/python scripts/dispatch_stress.py --quick    # ~1 minute
    .venv/bin/python scripts/dispatch_stress.py --failures /work/wt/failures   # also file each new failure shape

Every plan family of ``chaski_core.families`` plus the shipped ``plans/paper_fig2.yaml`` and
``plans/barrett_two_arm.yaml``, each compiled once, is simulated under three networks (no noise;
5 ms delay + 5 ms jitter; 10 ms delay + 20 ms jitter + 30% duplicates) and four robot timings
(finish uniformly inside the commanded window, at its low end, at its high end, at a random end).
A run fails if it does not complete or the agents end with different histories; every completed
trace is checked against the plan's semantics with ``chaski_core.trace.check_trace``. The runs
with uniform robots are repeated with the dispatchers moved onto the live candidates on every
prune (``reroot=1.0``): the run must not change at all. Each failure is printed with a one-line
command that reproduces it. Exit code 1 if anything failed.

With ``--grow N,M`` every plan is dispatched instead on N components drawn from its decision
diagram, topped up with M drawn anew after each execution instant (``chaski_core.dispatch.grow``;
the switch 0.2 s after the growth point). A draw whose every candidate is doomed before the
epoch under the run's settle interval is counted apart ("undrawn": the dispatcher refuses to start
and names the largest D that works; no growth can help before the epoch), not as a failure.
``--grow-threads`` runs the growth jobs on threads beside the calls, as the ROS node does; the
repeat with ``reroot=1.0`` runs them between calls, so it also checks that threads change nothing.
"""

from __future__ import annotations

import argparse
import collections
import hashlib
import multiprocessing
import re
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from chaski_core import InfeasiblePlanError, ica_map, parse_plan
from chaski_core.diagram import decision_diagram
from chaski_core.dispatch import CandidateTable
from chaski_core.dispatch.grow import Growth
from chaski_core.families import FAMILIES, generate
from chaski_core.sample import sampled_components
from chaski_core.sim import ROBOT_TIMINGS, SimConfig, simulate
from chaski_core.trace import check_trace

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = {"fig2": ROOT / "plans" / "paper_fig2.yaml", "two-arm": ROOT / "plans" / "barrett_two_arm.yaml"}
#: (label, delay s, jitter s, duplicate probability)
NETWORKS = (("quiet", 0.0, 0.0, 0.0), ("5+5ms", 0.005, 0.005, 0.0), ("10+20ms+dup", 0.01, 0.02, 0.3))
#: with --grow: from a growth point to the switch (s)
GROW_LEAD = 0.2
#: how the dispatcher refuses a table whose every candidate is doomed before the epoch
UNDRAWN = "no schedule leaves the settle interval"


@dataclass(frozen=True)
class Job:
    """One plan and the simulation seeds to run it with (every network and robot timing each)."""

    family: str
    seed: int  # the plan's seed in its family (0 for a shipped plan)
    sim_seeds: tuple[int, ...]
    grow: tuple[int, int] | None = None  # (N drawn, M drawn anew per growth point)
    grow_threads: bool = False  # the growth jobs on threads beside the calls (``SimConfig.grow_threads``)


@dataclass
class Run:
    family: str
    plan_seed: int
    plan: str
    net: str
    timing: str
    sim_seed: int
    status: str  # ok | failed | invalid | disagree | rerooted | crash | undrawn
    reason: str = ""
    grow: tuple[int, int] | None = None
    switches: int = 0  # with --grow: switches onto a grown table, over the agents
    abandoned: int = 0  # and switches abandoned (an old witness not one on the grown table)


def _doc(family: str, seed: int) -> dict[str, Any]:
    if family in SHIPPED:
        data: dict[str, Any] = yaml.safe_load(SHIPPED[family].read_text())
        return data
    return generate(family, seed)


def _run_job(job: Job) -> tuple[Job, str, list[Run], float]:
    """Compile the job's plan once and simulate it under every configuration."""
    t0 = time.perf_counter()
    doc = _doc(job.family, job.seed)
    plan = parse_plan(doc, doc["name"])
    comps = None
    try:
        if job.grow is None:
            table = CandidateTable.from_compiled(ica_map(plan))
        else:
            dg = decision_diagram(plan)
            if not dg.components_feasible:
                raise InfeasiblePlanError(plan.name)
            comps = sampled_components(dg, job.grow[0])
            table = CandidateTable.from_components(comps)
    except InfeasiblePlanError:
        return job, plan.name, [], time.perf_counter() - t0
    runs = []
    for sim_seed in job.sim_seeds:
        grow = None if job.grow is None else Growth(job.grow[1], GROW_LEAD, seed=sim_seed)
        for net, delay, jitter, dup in NETWORKS:
            for timing in ROBOT_TIMINGS:
                cfg = SimConfig(
                    seed=sim_seed,
                    delay=delay,
                    jitter=jitter,
                    duplicate=dup,
                    robot_timing=timing,
                    grow=grow,
                    grow_threads=job.grow_threads,
                )
                run = Run(job.family, job.seed, plan.name, net, timing, sim_seed, "ok", grow=job.grow)
                try:
                    result = simulate(table, cfg, comps)
                    run.switches = sum(g.switches for g in result.growth.values())
                    run.abandoned = sum(g.abandoned for g in result.growth.values())
                    if not result.completed and grow is not None and str(result.reason).startswith(UNDRAWN):
                        run.status, run.reason = "undrawn", str(result.reason)
                    elif not result.completed:
                        run.status, run.reason = "failed", str(result.reason)
                    elif not result.agents_agree:
                        run.status, run.reason = "disagree", "the agents ended with different histories"
                    elif violations := check_trace(plan, result.trace):
                        run.status, run.reason = "invalid", "; ".join(violations[:3])
                    elif timing == "uniform":
                        again = SimConfig(seed=sim_seed, delay=delay, jitter=jitter, duplicate=dup, reroot=1.0, grow=grow)
                        moved = simulate(table, again, comps)
                        if moved.histories != result.histories or moved.logs != result.logs:
                            run.status, run.reason = "rerooted", "re-rooting on every prune changed the run"
                except Exception as exc:  # a crash is a finding, not the end of the stress run
                    run.status = "crash"
                    run.reason = f"{type(exc).__name__}: {exc} ({traceback.extract_tb(exc.__traceback__)[-1].name})"
                runs.append(run)
    return job, plan.name, runs, time.perf_counter() - t0


def _net_args(net: str) -> str:
    _, delay, jitter, dup = next(n for n in NETWORKS if n[0] == net)
    return f"--delay-ms {1000 * delay:g} --jitter-ms {1000 * jitter:g} --duplicate {dup:g}"


def plan_path(run: Run) -> str:
    """Where the plan of ``run`` is (shipped) or how to write it (generated)."""
    if run.family in SHIPPED:
        return str(SHIPPED[run.family].relative_to(ROOT))
    return f"<(.venv/bin/python -m chaski_core.families {run.family} {run.plan_seed})"


def repro(run: Run, path: str | None = None) -> str:
    """The one-line command that reproduces ``run`` (from the repository root)."""
    timing = "" if run.timing == "uniform" else f" --robot-timing {run.timing}"
    grow = (
        ""
        if run.grow is None
        else f" --candidates {run.grow[0]} --grow {run.grow[1]} --grow-lead {GROW_LEAD:g} --grow-seed {run.sim_seed}"
    )
    return f".venv/bin/chaski simulate {path or plan_path(run)} --seed {run.sim_seed} {_net_args(run.net)}{timing}{grow}"


def shape(reason: str) -> str:
    """A failure's shape: its message with event names and numbers abstracted away."""
    s = re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", reason)
    s = re.sub(r"^\S+ can no longer", "EVENT can no longer", s)
    s = re.sub(r"(claim for|pending:) .*", r"\1 ...", s)
    return s


def jobs_for(args: argparse.Namespace) -> list[Job]:
    seeds = tuple(range(args.first_sim_seed, args.first_sim_seed + args.sim_seeds))
    chosen = args.only.split(",") if args.only else [*FAMILIES, *SHIPPED]
    unknown = [f for f in chosen if f not in FAMILIES and f not in SHIPPED]
    if unknown:
        raise SystemExit(f"--only: unknown famil{'y' if len(unknown) == 1 else 'ies'} {', '.join(unknown)}")
    g, th = args.grow, args.grow_threads
    jobs = [
        Job(f, s, seeds, g, th) for f in FAMILIES if f in chosen for s in range(args.first_plan, args.first_plan + args.plans)
    ]
    if "fig2" in chosen:
        jobs.append(Job("fig2", 0, tuple(range(args.first_sim_seed, args.first_sim_seed + args.fig2_seeds)), g, th))
    if args.two_arm_seeds and "two-arm" in chosen:
        jobs.append(Job("two-arm", 0, tuple(range(args.first_sim_seed, args.first_sim_seed + args.two_arm_seeds)), g, th))
    # longest first, so the two workers finish together
    jobs.sort(key=lambda j: (j.family != "two-arm", j.family != "fig2"))
    return jobs


def file_failures(folder: Path, runs: list[Run], per_shape: int) -> int:
    """Write each new failure shape (family, quiet or noisy network, robot timing, message shape) into ``folder``:
    the plan as YAML and a line in INDEX.md. Shapes already in INDEX.md are skipped."""
    folder.mkdir(parents=True, exist_ok=True)
    index = folder / "INDEX.md"
    text = index.read_text() if index.exists() else "# Dispatcher failures found by scripts/dispatch_stress.py\n\n"
    seen = collections.Counter(re.findall(r"<!-- key: (.*?) -->", text))
    added = 0
    lines = []
    for run in runs:
        noise = "quiet" if run.net == "quiet" else "noisy"
        key = f"{run.family} | {noise} | robots {run.timing} | {run.status} | {shape(run.reason)}"
        if seen[key] >= per_shape:
            continue
        seen[key] += 1
        stem = SHIPPED[run.family].stem if run.family in SHIPPED else run.plan
        text_yaml = yaml.safe_dump(_doc(run.family, run.plan_seed), sort_keys=False, default_flow_style=None)
        target = folder / f"{stem}.yaml"
        if target.exists() and target.read_text() != text_yaml:  # another plan of that name (an older generator)
            target = folder / f"{stem}-{hashlib.sha256(text_yaml.encode()).hexdigest()[:8]}.yaml"
        if not target.exists():
            target.write_text(text_yaml)
        lines.append(
            f"- `{repro(run, str(target))}`  \n  {run.family}, {run.net}, robots {run.timing}: {run.status}: {run.reason} <!-- key: {key} -->\n"
        )
        added += 1
    if lines:
        index.write_text(text + "".join(lines))
    return added


def _grow_arg(text: str) -> tuple[int, int]:
    try:
        n, m = (int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"need N,M (two positive integers), got {text!r}") from None
    if n < 1 or m < 1:
        raise argparse.ArgumentTypeError(f"need N,M (two positive integers), got {text!r}")
    return n, m


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="a ~1 minute run: few plans and seeds, no two-arm plan")
    p.add_argument("--plans", type=int, default=None, help="plans per family (default 100; quick 12)")
    p.add_argument("--sim-seeds", type=int, default=None, help="simulation seeds per plan (default 3; quick 1)")
    p.add_argument("--fig2-seeds", type=int, default=None, help="seeds for plans/paper_fig2.yaml (default 40; quick 5)")
    p.add_argument("--two-arm-seeds", type=int, default=None, help="seeds for plans/barrett_two_arm.yaml (default 3; quick 0)")
    p.add_argument("--only", metavar="F1,F2", help=f"only these families (of {', '.join([*FAMILIES, *SHIPPED])})")
    p.add_argument("--first-plan", type=int, default=0)
    p.add_argument("--first-sim-seed", type=int, default=1)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--failures", type=Path, help="file new failure shapes (plan YAML + INDEX.md line) in this folder")
    p.add_argument("--per-shape", type=int, default=1, help="examples filed per failure shape (default 1)")
    p.add_argument("--list", type=int, default=60, help="print at most this many failures (default 60)")
    p.add_argument("--out", type=Path, help="write every failure here, one line each: reproduction, then the message")
    p.add_argument(
        "--grow",
        type=_grow_arg,
        metavar="N,M",
        help="dispatch on N components drawn from the diagram, M more drawn after each instant (chaski_core.dispatch.grow)",
    )
    p.add_argument(
        "--grow-threads",
        action="store_true",
        help="with --grow: run the growth jobs on threads beside the calls, as the ROS node does",
    )
    args = p.parse_args(argv)
    if args.grow_threads and args.grow is None:
        raise SystemExit("--grow-threads: give --grow N,M too")
    quick = args.quick
    args.plans = args.plans if args.plans is not None else (12 if quick else 100)
    args.sim_seeds = args.sim_seeds if args.sim_seeds is not None else (1 if quick else 3)
    args.fig2_seeds = args.fig2_seeds if args.fig2_seeds is not None else (5 if quick else 40)
    args.two_arm_seeds = args.two_arm_seeds if args.two_arm_seeds is not None else (0 if quick else 3)

    jobs = jobs_for(args)
    t0 = time.perf_counter()
    runs: list[Run] = []
    infeasible: collections.Counter[str] = collections.Counter()
    plans: collections.Counter[str] = collections.Counter()
    busy: collections.Counter[str] = collections.Counter()
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(args.workers) as pool:
        for done, (job, _name, got, seconds) in enumerate(pool.imap_unordered(_run_job, jobs), 1):
            plans[job.family] += 1
            busy[job.family] += seconds
            if not got:
                infeasible[job.family] += 1
            runs += got
            if sys.stderr.isatty():
                print(f"\r{done}/{len(jobs)} plans, {len(runs)} runs, {time.perf_counter() - t0:.0f} s", end="", file=sys.stderr)
            elif done % max(1, len(jobs) // 10) == 0:
                print(
                    f"{done}/{len(jobs)} plans, {len(runs)} runs, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True
                )
    if sys.stderr.isatty():
        print(file=sys.stderr)
    wall = time.perf_counter() - t0

    families = [*FAMILIES, *SHIPPED]
    statuses = ("ok", "failed", "invalid", "disagree", "rerooted", "crash", *(("undrawn",) if args.grow else ()))
    head = f"{'family':<11} {'plans':>5} {'infeas':>6} {'runs':>6} " + " ".join(f"{s:>8}" for s in statuses) + f" {'cpu s':>7}"
    print(head)
    print("-" * len(head))
    by = collections.Counter((r.family, r.status) for r in runs)
    for fam in families:
        if not plans[fam]:
            continue
        n = sum(by[(fam, s)] for s in statuses)
        print(
            f"{fam:<11} {plans[fam]:>5} {infeasible[fam]:>6} {n:>6} "
            + " ".join(f"{by[(fam, s)]:>8}" for s in statuses)
            + f" {busy[fam]:>7.0f}"
        )
    bad = [r for r in runs if r.status not in ("ok", "undrawn")]
    total = collections.Counter(r.status for r in runs)
    print(
        f"{len(runs)} runs over {sum(plans.values())} plans ({sum(infeasible.values())} infeasible) in {wall:.0f} s: "
        f"{total['failed']} failed, {total['invalid']} invalid, {total['disagree']} disagree, "
        f"{total['rerooted']} changed by re-rooting, {total['crash']} crashed"
        + (
            f"; {total['undrawn']} on a draw doomed before the epoch; {sum(r.switches for r in runs)} switches onto a"
            f" grown table, {sum(r.abandoned for r in runs)} abandoned"
            if args.grow
            else ""
        )
    )
    if bad:
        cells = collections.Counter((r.net, r.timing) for r in bad)
        print("failures by network x robot timing:")
        print(f"  {'':<12}" + "".join(f"{t:>9}" for t in ROBOT_TIMINGS))
        for net, *_ in NETWORKS:
            print(f"  {net:<12}" + "".join(f"{cells[(net, t)]:>9}" for t in ROBOT_TIMINGS))
        print("failure shapes:")
        for key, count in collections.Counter(f"{r.status}: {shape(r.reason)}" for r in bad).most_common():
            print(f"  {count:5d}  {key}")
        print(f"failures (first {min(args.list, len(bad))} of {len(bad)}), each with its reproduction:")
        for r in bad[: args.list]:
            print(f"  {r.plan} [{r.net}, robots {r.timing}]: {r.status}: {r.reason}\n    {repro(r)}")
    if args.out:
        args.out.write_text(
            "".join(f"{repro(r)}\t# {r.family}, {r.net}, robots {r.timing}: {r.status}: {r.reason}\n" for r in bad)
        )
    if args.failures and bad:
        added = file_failures(args.failures, bad, args.per_shape)
        print(f"filed {added} new failure shape(s) in {args.failures}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
