"""Claim delivery over DDS between agent processes while they dispatch, and runs of a plan by rate.

    .venv/bin/python bench/ros_latency.py latency [--agents 4] [--activities 180] [--settle-ms 100]
    .venv/bin/python bench/ros_latency.py rates PLAN --rates 1 2 4 [--settle-ms 2000] [--runs 1]

``latency`` generates a chain plan (activity i done by agent i mod k, each waiting for the one
before, so every claim is needed), runs it with ``chaski launch`` at real time, and reads the wall
clock stamps every agent keeps of each claim it published and received (``claim_wall`` in its
trace): one-way delivery is receive minus send on the machine's one clock, per (claim, receiver).
``rates`` runs PLAN at each rate and reports completion, late claims and divergences per run.
Results are printed as JSON and written under bench/results/.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent

__all__ = ["chain_plan", "main"]


def chain_plan(agents: int, activities: int, lo: float = 0.3, hi: float = 0.5) -> dict[str, Any]:
    names = [chr(ord("a") + i) for i in range(agents)]
    acts = [{"id": f"act{i}", "options": {names[i % agents]: [lo, hi]}} for i in range(activities)]
    cons: list[dict[str, Any]] = [{"from": f"act{i}.end", "to": f"act{i + 1}.start"} for i in range(activities - 1)]
    cons.append({"from": "s", "to": "e", "min": 0, "max": activities * 10.0})
    cons.append({"from": f"act{activities - 1}.end", "to": "e"})
    return {"format": "chaski-plan/1", "name": f"chain-{agents}x{activities}", "agents": names, "epoch": "s", "events": ["s", "e"],
            "activities": acts, "constraints": cons}  # fmt: skip


def _launch(plan: Path, out: Path, *extra: str, timeout: float = 1800) -> tuple[int, float]:
    argv = [sys.executable, "-m", "chaski_ros.launch", str(plan), "--out", str(out), "--quiet", *extra]
    t0 = time.monotonic()
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, check=False)
    return proc.returncode, time.monotonic() - t0


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q * (len(xs) - 1)))]


def latency(args: argparse.Namespace) -> dict[str, Any]:
    tmp = Path(tempfile.mkdtemp(prefix="chaski-bench-"))
    plan = tmp / "chain.yaml"
    plan.write_text(yaml.safe_dump(chain_plan(args.agents, args.activities)))
    code, wall = _launch(plan, tmp / "out", "--settle-ms", str(args.settle_ms))
    docs = {p.name.split(".")[0]: json.loads(p.read_text()) for p in (tmp / "out").glob("*.trace.json")}
    sent: dict[str, float] = {}
    for who, d in docs.items():
        for seq, t in d["claim_wall"]["sent"].items():
            sent[f"{who}:{seq}"] = t
    one_way = [(t - sent[key]) * 1e3 for d in docs.values() for key, t in d["claim_wall"]["received"].items() if key in sent]
    late = sum(d["stats"]["late_claims"] for d in docs.values())
    return {
        "what": "one-way claim delivery between agent processes (ms), real time, while dispatching",
        "plan": f"chain of {args.activities} activities over {args.agents} agents",
        "settle_ms": args.settle_ms,
        "launch_exit": code,
        "wall_s": round(wall, 1),
        "deliveries": len(one_way),
        "p50_ms": round(statistics.median(one_way), 3) if one_way else None,
        "p99_ms": round(_pct(one_way, 0.99), 3) if one_way else None,
        "max_ms": round(max(one_way), 3) if one_way else None,
        "late_claims": late,
        "slowest_dispatcher_call_ms": round(max(d["calls"]["max_wall_s"] for d in docs.values()) * 1e3, 1) if docs else None,
    }


def rates(args: argparse.Namespace) -> dict[str, Any]:
    rows = []
    for rate in args.rates:
        for run in range(args.runs):
            tmp = Path(tempfile.mkdtemp(prefix="chaski-bench-"))
            extra = ["--rate", str(rate), "--settle-ms", str(args.settle_ms), "--seed", str(run)]
            extra += ["--loss-timeout", str(args.loss_timeout), "--heartbeat", "1"]
            code, wall = _launch(Path(args.plan), tmp, *extra)
            docs = [json.loads(p.read_text()) for p in tmp.glob("*.trace.json")]
            rows.append(
                {
                    "rate": rate,
                    "run": run,
                    "ok": code == 0,
                    "wall_s": round(wall, 1),
                    "late_claims": sum(d["stats"]["late_claims"] for d in docs),
                    "divergences": sum(d["stats"]["divergences"] for d in docs),
                    "slowest_call_ms": round(max((d["calls"]["max_wall_s"] for d in docs), default=0) * 1e3, 1),
                    "reason": next((d["reason"] for d in docs if not d["completed"]), None),
                }
            )
            print(json.dumps(rows[-1]), file=sys.stderr)
    return {"plan": args.plan, "settle_ms": args.settle_ms, "rows": rows}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    la = sub.add_parser("latency")
    la.add_argument("--agents", type=int, default=4)
    la.add_argument("--activities", type=int, default=180)
    la.add_argument("--settle-ms", type=float, default=100.0)
    ra = sub.add_parser("rates")
    ra.add_argument("plan")
    ra.add_argument("--rates", type=float, nargs="+", default=[1, 2, 4])
    ra.add_argument("--runs", type=int, default=1)
    ra.add_argument("--settle-ms", type=float, default=2000.0)
    ra.add_argument("--loss-timeout", type=float, default=20.0)
    args = ap.parse_args(argv)
    result = latency(args) if args.cmd == "latency" else rates(args)
    result["machine"] = {
        "cpus": __import__("os").cpu_count(),
        "python": platform.python_version(),
        "when": time.strftime("%Y-%m-%d %H:%M"),
    }
    print(json.dumps(result, indent=1))
    out = ROOT / "bench" / "results" / f"ros_{args.cmd}_{time.strftime('%Y%m%d_%H%M%S')}.json"
    out.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
