"""What growing the drawn candidates costs a team over DDS: runs with and without growth, side by side.

    .venv/bin/python bench/ros_growth.py [PLAN] [--candidates 300] [--grow 100] [--grow-lead 2]
        [--rate 2] [--settle-ms 200] [--runs 3] [--nice 10 0]

Runs PLAN (default the six-ball two-arm plan) with ``chaski launch --candidates N``, plain and
growing (``--grow M``, the build thread at each nice value given, ``$CHASKI_GROW_NICE``),
interleaved run by run so the machine's load falls on every configuration alike. Prints per
configuration the runs clean (exit 0, identical valid traces, zero late claims and divergences,
the agents' growth alike: switches, components added, the table at the end),
late wake-ups (the node's count of timer wake-ups later than D/2), the slowest dispatcher call
(wall, and CPU without a garbage collector pass), and for the growing runs the switches, the
components added, the switches that waited for a build, and the slowest build. JSON is printed
and written under bench/results/.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent

__all__ = ["main"]


def _run(plan: Path, out: Path, extra: list[str], env: dict[str, str]) -> dict[str, Any]:
    argv = [sys.executable, "-m", "chaski_ros.launch", str(plan), "--out", str(out), "--quiet", *extra]
    t0 = time.monotonic()
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=1800, check=False, env=env)
    wall = time.monotonic() - t0
    docs = [json.loads(p.read_text()) for p in sorted(out.glob("*.trace.json"))]
    same = len(docs) >= 2 and all(d["events"] == docs[0]["events"] for d in docs)
    row: dict[str, Any] = {
        "exit": proc.returncode,
        "wall_s": round(wall, 1),
        "identical": same,
        "late_claims": sum(d["stats"].get("late_claims", 0) for d in docs),
        "divergences": sum(d["stats"].get("divergences", 0) for d in docs),
        "late_wakes": [d["calls"]["late_wakes"] for d in docs],
        "max_call_wall_ms": round(max((d["calls"]["max_wall_s"] for d in docs), default=0) * 1e3, 2),
        "max_call_cpu_ms": round(max((d["calls"]["max_cpu_no_gc_s"] for d in docs), default=0) * 1e3, 2),
    }
    grown = [d["growth"] for d in docs if "growth" in d]
    if grown:
        row.update(
            switches=[g["switches"] for g in grown],
            added=[g["added"] for g in grown],
            late_builds=[g["late_builds"] for g in grown],
            max_build_s=round(max(g["max_build_s"] for g in grown), 3),
        )
    # the agents grow alike (functions of the common history): the same switches, tables and additions
    alike = all(
        (g["switches"], g["added"], g["candidates"]) == (grown[0]["switches"], grown[0]["added"], grown[0]["candidates"])
        for g in grown
    )
    row["clean"] = proc.returncode == 0 and same and alike and row["late_claims"] == 0 and row["divergences"] == 0
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("plan", nargs="?", default=str(ROOT / "plans" / "barrett_two_arm_6balls.yaml"))
    ap.add_argument("--candidates", type=int, default=300)
    ap.add_argument("--grow", type=int, default=100)
    ap.add_argument("--grow-lead", type=float, default=2.0)
    ap.add_argument("--rate", type=float, default=2.0)
    ap.add_argument("--settle-ms", type=float, default=200.0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--nice", type=int, nargs="+", default=[10, 0], help="the build thread's nice values to run")
    args = ap.parse_args(argv)
    base = ["--candidates", str(args.candidates), "--rate", str(args.rate), "--settle-ms", str(args.settle_ms)]
    base += ["--loss-timeout", "20"]
    configs: list[tuple[str, list[str], dict[str, str]]] = [("plain", base, dict(os.environ))]
    for nice in args.nice:
        grow = [*base, "--grow", str(args.grow), "--grow-lead", str(args.grow_lead)]
        configs.append((f"grow nice {nice}", grow, {**os.environ, "CHASKI_GROW_NICE": str(nice)}))
    rows: dict[str, list[dict[str, Any]]] = {name: [] for name, _, _ in configs}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.runs):
            for name, extra, env in configs:
                out = Path(tmp) / f"{name.replace(' ', '_')}-{r}"
                rows[name].append(_run(Path(args.plan), out, [*extra, "--seed", str(r)], env))
                print(name, json.dumps(rows[name][-1]), file=sys.stderr)
    summary = {}
    for name, got in rows.items():
        summary[name] = {
            "clean": f"{sum(x['clean'] for x in got)}/{len(got)}",
            "late_wakes_per_agent_max": max(max(x["late_wakes"]) for x in got),
            "late_wakes_total": sum(sum(x["late_wakes"]) for x in got),
            "max_call_wall_ms": max(x["max_call_wall_ms"] for x in got),
            "max_call_cpu_ms": max(x["max_call_cpu_ms"] for x in got),
            **(
                {
                    "switches": sorted({s for x in got for s in x["switches"]}),
                    "late_builds_total": sum(sum(x["late_builds"]) for x in got),
                    "max_build_s": max(x["max_build_s"] for x in got),
                }
                if "switches" in got[0]
                else {}
            ),
        }
    doc = {"args": vars(args), "machine": platform.node(), "cpus": os.cpu_count(), "summary": summary, "runs": rows}
    print(json.dumps(summary, indent=1))
    results = ROOT / "bench" / "results"
    results.mkdir(parents=True, exist_ok=True)
    (results / f"{time.strftime('%Y-%m-%d')}-ros-growth.json").write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
