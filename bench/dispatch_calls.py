"""Per-call dispatcher work, OLD against NEW in one run: the wall time of every single call.

    nice .venv/bin/python bench/dispatch_calls.py                 # OLD = 1de1563 (main), NEW = this tree
    nice .venv/bin/python bench/dispatch_calls.py --old main --two-arm-seeds 20 --plans 5 --seeds 4
    .venv/bin/python bench/dispatch_calls.py --quick               # a smoke run (~1 minute)

Every call a simulated run makes into a ``Dispatcher`` is timed and filed by kind: ``start``;
``epoch`` (the call in which the epoch is executed, whatever its kind); ``claim``, ``execution``,
``ready/hb``, ``loss`` (``on_message`` with a Claim, an Execution, a Ready or Heartbeat, a
LossClaim); ``robot done`` (``on_robot_done``); ``tick``. Scenarios: the two-arm plan
(``plans/barrett_two_arm.yaml``) and the loose n = 16 bench plans (``chaski_core.bench.random_plan``
with 16 activities and 2 agents, drawn by seed in order and kept when their count of feasible
components falls in the paper's loose category, 1501-5000, as ``chaski bench`` sorts them),
and with ``--six-ball-seeds`` the six-ball plan (``plans/barrett_two_arm_6balls.yaml``) on
``--candidates`` components drawn from its decision diagram (``chaski_core.sample``; issue 12's
goal: every call after ``start()`` under 10 ms), each simulated with 5 ms delay + 5 ms jitter. Each plan is compiled once per tree; every run gets
a fresh ``CandidateTable`` (its caches start cold; within a run the simulated agents share one
table, as ``chaski_core.sim`` does).

OLD is a git ref exported with ``git archive`` into a temporary directory; NEW is the working
tree. Each runs in a worker subprocess of its own (``PYTHONPATH`` pointing at its
``chaski_core``) that compiles each plan once and then simulates on request; the two are
driven in turn, in ABBA order, so machine noise hits both alike. Both get the same plan
documents and seeds. Two tables give p50, p99 and max (ms) per kind and NEW/OLD ratios: wall
time, and process CPU time (blind to the process being descheduled, which on a shared machine
is what makes a wall-time maximum); each ends with the largest call after ``start()``, before
the epoch and from the epoch on, against the goals of issue 9 (10 ms two-arm, 5 ms n = 16).
Each worker freezes the compiled plans once compiled (``gc.freeze``), as a real-time node would
once its plan is loaded, so that no full collection of them lands inside a timed call, and
collects each run's garbage after it (outside the timed calls: an agent runs one plan per
process; ``--no-gc-freeze`` to measure without either); a call during which the collector ran anyway says so, with
how long it ran, and the largest call without one is given beside the largest. Last, whether OLD and NEW decided alike: a
digest per run of what every call returned (messages, robot commands, wake-up), the logs and the
counters, compared OLD against NEW.
"""

from __future__ import annotations

import argparse
import gc
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
Results = dict[str, dict[str, dict[str, list[Any]]]]  # scenario -> OLD/NEW -> kind -> samples
KINDS = ("start", "epoch", "claim", "execution", "ready/hb", "loss", "robot done", "tick")
GOALS = {"two-arm": 0.010, "n16-loose": 0.005, "six-balls": 0.010}  # issues 9 and 12: max per call after start()


# ---------------------------------------------------------------- worker (runs inside OLD or NEW)


# (wall s, process CPU s, 1 if the epoch had been executed by the call's end, the call's simulated time,
# the wall s the garbage collector ran inside the call)
Sample = tuple[float, float, int, float, float]


def _instrument(samples: dict[str, list[Sample]], epoch: list[str], record: list[Any]) -> None:
    """Wrap the Dispatcher's four entry points so each call's wall time is filed by kind
    (``epoch[0]``: the current plan's epoch, read from the document, not the dispatcher's insides),
    and what each call returned goes into the run's digest (``record[0]``, a sha256)."""
    from chaski_core.dispatch import Dispatcher
    from chaski_core.protocol import Claim, Execution, Heartbeat, LossClaim, Ready

    def kind_of(name: str, args: tuple[Any, ...]) -> str:
        if name == "on_message":
            msg = args[0]
            if isinstance(msg, Claim):
                return "claim"
            if isinstance(msg, Execution):
                return "execution"
            if isinstance(msg, (Ready, Heartbeat)):
                return "ready/hb"
            if isinstance(msg, LossClaim):
                return "loss"
            return "other"
        return {"start": "start", "on_robot_done": "robot done", "tick": "tick"}[name]

    depth = [0]  # the entry points call each other (on_message ends in tick): time only the outermost
    collecting = [0.0, 0.0]  # the garbage collector: when its current pass began, its passes' total so far

    def on_gc(phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            collecting[0] = time.perf_counter()
        else:
            collecting[1] += time.perf_counter() - collecting[0]

    gc.callbacks.append(on_gc)
    held: dict[str, tuple[str, Any, list[Any], list[Any]]] = {}  # per agent, the output of its work left

    def wrap(name: str) -> None:
        inner: Callable[..., Any] = getattr(Dispatcher, name)

        def timed(self: Any, *args: Any, **kwargs: Any) -> Any:
            if depth[0]:
                return inner(self, *args, **kwargs)
            before = epoch[0] in self.history()
            depth[0] += 1
            try:
                g0 = collecting[1]
                c0 = time.process_time()
                t0 = time.perf_counter()
                out = inner(self, *args, **kwargs)
                wall = time.perf_counter() - t0
                cpu = time.process_time() - c0
                swept = collecting[1] - g0
            finally:
                depth[0] -= 1
            after = epoch[0] in self.history()
            kind = "epoch" if not before and after else kind_of(name, args)
            now = float(args[0] if name in ("start", "tick") else args[1])
            # outside the timed span: what the call decided, as tests/test_dispatch_golden.py digests
            # it (a call that leaves work and the calls that go on with it at once count as one)
            first, at, messages, commands = held.pop(self.agent, (name, args[-1], [], []))
            messages, commands = messages + out.messages, commands + out.commands
            if out.wake_at is not None and out.wake_at <= now:
                held[self.agent] = (first, at, messages, commands)
            else:
                record[0].update(repr((self.agent, first, at, messages, commands, out.wake_at)).encode())
            samples.setdefault(kind, []).append((wall, cpu, int(after), now, swept))
            return out

        setattr(Dispatcher, name, timed)

    for name in ("start", "on_message", "on_robot_done", "tick"):
        wrap(name)


def worker() -> int:
    """Serve requests on stdin (one JSON line each): compile a plan once, simulate it per seed."""
    from chaski_core import ica_map, parse_plan
    from chaski_core.dispatch import CandidateTable
    from chaski_core.sim import SimConfig, simulate

    samples: dict[str, list[Sample]] = {}
    epoch = ["s"]
    record: list[Any] = [hashlib.sha256()]
    _instrument(samples, epoch, record)
    compiled: dict[str, Any] = {}
    for line in sys.stdin:
        req = json.loads(line)
        key = req["key"]
        if key not in compiled:
            t0 = time.perf_counter()
            plan = parse_plan(req["doc"], key)
            if req.get("candidates"):  # a plan past enumeration: components drawn from its decision diagram
                from chaski_core.diagram import decision_diagram
                from chaski_core.sample import sampled_components

                compiled[key] = sampled_components(decision_diagram(plan), int(req["candidates"]))
            else:
                compiled[key] = ica_map(plan)
            compile_s = time.perf_counter() - t0
            if req.get("freeze", True):
                # the compiled plans (some 10^5 objects) are kept out of the collector's scans, as a
                # real-time node does once its plan is loaded: else a full collection (about 0.1 s
                # here) lands in whichever dispatcher call happens to trigger it. Only they are
                # alive now (the last run's objects were dropped), so nothing else is kept for good
                gc.collect()
                gc.freeze()
        else:
            compile_s = 0.0
        # a fresh table per run: its lazily filled caches start cold, as on a node that runs the plan once
        made = compiled[key]
        table = CandidateTable.from_components(made) if req.get("candidates") else CandidateTable.from_compiled(made)
        samples.clear()
        record[0] = hashlib.sha256()
        epoch[0] = str(req["doc"].get("epoch", "s"))
        result = simulate(table, SimConfig(seed=req["seed"], delay=0.005, jitter=0.005, settle=req.get("settle")))
        record[0].update(
            repr((result.completed, result.reason, sorted(result.logs.items()), sorted(result.stats.items()))).encode()
        )
        reply = {
            "samples": samples,
            "completed": result.completed,
            "reason": result.reason,
            "compile_s": compile_s,
            "digest": record[0].hexdigest()[:24],
        }
        print(json.dumps(reply), flush=True)
        del table, result, reply  # nothing of a run outlives it (see the freeze above)
        samples.clear()
        if req.get("freeze", True):
            # its cyclic garbage too: else a later run's call pays for a full pass over it (n16-s6
            # seed 2 after seeds 0 and 1: 18.6 ms, 4,733 objects of the earlier runs), which an
            # agent, one plan per process, never meets
            gc.collect()
    return 0


# ---------------------------------------------------------------- driver


class Worker:
    """One tree's worker subprocess."""

    def __init__(self, label: str, core: Path) -> None:
        env = {**os.environ, "PYTHONPATH": str(core)}
        self.label = label
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
            cwd=tempfile.gettempdir(),  # not the repository: the tree's chaski_core comes from PYTHONPATH alone
        )
        self.where = self._where(core)

    def _where(self, core: Path) -> str:
        out = subprocess.run(
            [sys.executable, "-c", "import chaski_core.dispatch as d; print(d.__file__)"],
            env={**os.environ, "PYTHONPATH": str(core)},
            capture_output=True,
            text=True,
            check=True,
            cwd=tempfile.gettempdir(),
        ).stdout.strip()
        if not out.startswith(str(core)):
            raise SystemExit(f"{self.label}: chaski_core resolves to {out}, not under {core}")
        return out

    def run(
        self, key: str, doc: dict[str, Any], seed: int, freeze: bool = True, settle: float | None = None, candidates: int = 0
    ) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        req = {"key": key, "doc": doc, "seed": seed, "freeze": freeze, "settle": settle, "candidates": candidates}
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"{self.label} worker died (exit {self.proc.wait()})")
        reply: dict[str, Any] = json.loads(line)
        return reply

    def close(self) -> None:
        if self.proc.stdin:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


def export(ref: str, into: Path) -> Path:
    """``git archive`` of ``ref``'s chaski_core into ``into``; returns the package's parent dir."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", ref], capture_output=True, text=True, check=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "chaski_core"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    print(f"OLD = {ref} ({sha.stdout.strip()}) exported to {into}", file=sys.stderr)
    return into / "chaski_core"


def loose_n16(count: int) -> list[tuple[int, dict[str, Any]]]:
    """The first ``count`` seeds of random_plan(16, 2, seed) in the loose category (drawn with NEW)."""
    sys.path.insert(0, str(ROOT / "chaski_core"))
    from chaski_core import InfeasiblePlanError, ica_map, parse_plan
    from chaski_core.bench import CATEGORIES, category_of, random_plan
    from chaski_core.compile import TooManyComponents

    top = CATEGORIES[-1][2]
    found: list[tuple[int, dict[str, Any]]] = []
    seed = 0
    while len(found) < count and seed < 400:
        doc = random_plan(16, 2, seed)
        try:
            comps = ica_map(parse_plan(doc), max_components=top, max_nodes=50 * top).components_feasible
        except (InfeasiblePlanError, TooManyComponents):
            comps = -1
        if category_of(comps) == "loose":
            found.append((seed, doc))
        seed += 1
    return found


def pct(xs: list[float], q: float) -> float:
    if not xs:
        return math.nan
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, math.ceil(q / 100 * len(s)) - 1))]


def table(results: Results, old: str, new: str, clock: int, slowest: int = 0) -> str:
    """One block per scenario: per kind, count and p50/p99/max (ms) for OLD and NEW, and NEW/OLD."""
    lines = []
    head = (
        f"{'kind':<11} {'calls':>7} | {'OLD p50':>8} {'p99':>8} {'max':>8} | {'NEW p50':>8} {'p99':>8} {'max':>8} | "
        f"{'x p50':>6} {'x p99':>6} {'x max':>6}"
    )
    what = ("wall", "process CPU")[clock]
    for scen, by_tree in results.items():
        lines += [f"{scen}: OLD {old}, NEW {new} ({what} ms per call; x = NEW/OLD)", head, "-" * len(head)]
        for kind in [*KINDS, "other"]:
            o = [x[clock] for x in by_tree["OLD"].get(kind, [])]
            n = [x[clock] for x in by_tree["NEW"].get(kind, [])]
            if not o and not n:
                continue
            so = [1000 * pct(o, q) for q in (50, 99, 100)]
            sn = [1000 * pct(n, q) for q in (50, 99, 100)]
            ratios = [b / a if a > 0 else math.nan for a, b in zip(so, sn, strict=True)]
            lines.append(
                f"{kind:<11} {len(n):>7} | "
                + " ".join(f"{v:>8.3f}" for v in so)
                + " | "
                + " ".join(f"{v:>8.3f}" for v in sn)
                + " | "
                + " ".join(f"{r:>6.2f}" for r in ratios)
            )
        goal = GOALS.get(scen)
        for tree in ("OLD", "NEW"):
            calls = [(k, x) for k, xs in by_tree[tree].items() for x in xs]
            pre = max((x[clock] for k, x in calls if k != "start" and not x[2]), default=0.0)
            on = max((x[clock] for k, x in calls if x[2]), default=0.0)
            worst = max(pre, on)
            met = "" if goal is None else f"; goal <= {1000 * goal:g} ms {'met' if worst <= goal else 'NOT met'}"
            lines.append(
                f"  {tree}: max per call after start(): {1000 * worst:.3f} ms "
                f"(before the epoch {1000 * pre:.3f}, from the epoch on {1000 * on:.3f}{met})"
            )
            swept = [x for k, x in calls if k != "start" and x[4] > 0]
            if swept:
                clean = max((x[clock] for k, x in calls if k != "start" and not x[4] > 0), default=0.0)
                lines.append(
                    f"        {len(swept)} calls after start() held a pass of the garbage collector; the largest"
                    f" call without one: {1000 * clean:.3f} ms"
                )
            top = sorted(((x[clock], k, x) for k, x in calls if k != "start"), key=lambda t: -t[0])[:slowest]
            for spent, k, x in top:
                swept = f"; the garbage collector ran {1000 * x[4]:.1f} ms of it" if x[4] > 0 else ""
                lines.append(f"      {1000 * spent:9.3f} ms  {k:<10} at t={x[3]:.3f}  ({x[5]} seed {x[6]}{swept})")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--old", default="1de1563", help="git ref of OLD (default 1de1563, main at the issue)")
    p.add_argument("--new-ref", default=None, help="measure this git ref as NEW instead of the working tree")
    p.add_argument("--two-arm-seeds", type=int, default=20, help="simulated two-arm runs per tree (default 20)")
    p.add_argument("--plans", type=int, default=5, help="loose n = 16 plans (default 5)")
    p.add_argument("--seeds", type=int, default=4, help="simulated runs per n = 16 plan (default 4)")
    p.add_argument("--six-ball-seeds", type=int, default=0, help="simulated six-ball runs per tree (default 0)")
    p.add_argument(
        "--candidates", type=int, default=500, help="six balls: components drawn from the decision diagram (default 500)"
    )
    p.add_argument("--quick", action="store_true", help="2 two-arm runs, 2 plans x 2 seeds")
    p.add_argument("--json", type=Path, help="also write every sample here")
    p.add_argument("--slowest", type=int, default=3, help="list this many slowest calls after start() per tree (CPU table)")
    p.add_argument(
        "--no-gc-freeze",
        action="store_true",
        help="leave the compiled plans to the garbage collector's scans (by default the workers gc.freeze() them)",
    )
    p.add_argument(
        "--settle-ms",
        type=float,
        default=None,
        help="the settle interval D of every run (default: the simulator's, delay + jitter + 10 ms = 20 ms)",
    )
    args = p.parse_args(argv)
    args.settle = None if args.settle_ms is None else args.settle_ms / 1e3
    if args.worker:
        return worker()
    if args.quick:
        args.two_arm_seeds, args.plans, args.seeds = 2, 2, 2
    import yaml

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="chaski-old-") as old_dir, tempfile.TemporaryDirectory(prefix="chaski-new-") as nd:
        old_core = export(args.old, Path(old_dir))
        new_core = export(args.new_ref, Path(nd)) if args.new_ref else ROOT / "chaski_core"
        new_label = args.new_ref or "working tree"
        jobs: list[tuple[str, str, dict[str, Any], int]] = []
        two_arm = yaml.safe_load((ROOT / "plans" / "barrett_two_arm.yaml").read_text())
        two_arm.pop("motions", None)  # the simulator's section: no part of dispatch, unknown to older cores
        jobs += [("two-arm", "two-arm", two_arm, s) for s in range(1, args.two_arm_seeds + 1)]
        for seed, doc in loose_n16(args.plans):
            jobs += [("n16-loose", f"n16-s{seed}", doc, s) for s in range(1, args.seeds + 1)]
        six = yaml.safe_load((ROOT / "plans" / "barrett_two_arm_6balls.yaml").read_text())
        six.pop("motions", None)
        jobs += [("six-balls", "six-balls", six, s) for s in range(1, args.six_ball_seeds + 1)]
        print(
            f"{len(jobs)} runs per tree, D = {'20 ms (default)' if args.settle_ms is None else f'{args.settle_ms:g} ms'}; "
            f"n = 16 loose plans: {sorted({k for sc, k, _, _ in jobs if sc == 'n16-loose'})}",
            file=sys.stderr,
        )
        workers = {"OLD": Worker("OLD", old_core), "NEW": Worker("NEW", new_core)}
        results: Results = {}
        failed: list[str] = []
        digests: dict[tuple[str, int], dict[str, str]] = {}  # (plan, seed) -> tree -> digest of the run
        compile_s: dict[str, dict[str, float]] = {"OLD": {}, "NEW": {}}
        try:
            for i, (scen, key, doc, seed) in enumerate(jobs):
                order = ("OLD", "NEW") if i % 4 in (0, 3) else ("NEW", "OLD")  # ABBA
                for tree in order:
                    drawn = args.candidates if scen == "six-balls" else 0
                    reply = workers[tree].run(key, doc, seed, freeze=not args.no_gc_freeze, settle=args.settle, candidates=drawn)
                    if reply["compile_s"]:
                        compile_s[tree][key] = reply["compile_s"]
                    digests.setdefault((key, seed), {})[tree] = reply["digest"]
                    if not reply["completed"]:
                        failed.append(f"{tree} {key} seed {seed}: {reply['reason']}")
                    into = results.setdefault(scen, {"OLD": {}, "NEW": {}})[tree]
                    for kind, xs in reply["samples"].items():
                        into.setdefault(kind, []).extend([*x, key, seed] for x in xs)
                if sys.stderr.isatty():
                    print(f"\r{i + 1}/{len(jobs)} runs, {time.perf_counter() - t0:.0f} s", end="", file=sys.stderr)
        finally:
            for w in workers.values():
                w.close()
        if sys.stderr.isatty():
            print(file=sys.stderr)
    print(table(results, args.old, new_label, 0))
    print(table(results, args.old, new_label, 1, args.slowest))
    for tree in ("OLD", "NEW"):
        print(f"compile {tree}: " + ", ".join(f"{k} {v:.2f} s" for k, v in compile_s[tree].items()))
    for line in failed:
        print(f"run not completed: {line}")
    differ = sorted(k for k, d in digests.items() if d["OLD"] != d["NEW"])
    print(
        f"decisions (digest of every call's messages, commands and wake-up, the logs and the counters): "
        f"{len(digests) - len(differ)} of {len(digests)} runs equal OLD vs NEW"
        + (": differ in " + ", ".join(f"{k} seed {s}" for k, s in differ) if differ else "")
    )
    print(f"total {time.perf_counter() - t0:.0f} s")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"old": args.old, "new": new_label, "samples": results, "failed": failed}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
