"""Claim delivery over DDS between agent processes while they dispatch, and runs of a plan by rate.

    .venv/bin/python bench/ros_latency.py latency [--agents 4] [--activities 180] [--settle-ms 100]
    .venv/bin/python bench/ros_latency.py rates PLAN --rates 1 2 4 [--settle-ms 2000] [--runs 1]
    .venv/bin/python bench/ros_latency.py settle PLAN --settle-ms 500 200 100 50 [--runs 20] [--stop-on-fail]

``latency`` generates a chain plan (activity i done by agent i mod k, each waiting for the one
before, so every claim is needed), runs it with ``chaski launch`` at real time, and reads the wall
clock stamps every agent keeps of each claim it published and received (``claim_wall`` in its
trace): one-way delivery is receive minus send on the machine's one clock, per (claim, receiver).
``rates`` runs PLAN at each rate (through a /clock process) and ``settle`` at each settle interval D
(at real time on the wall clock unless ``--rate``); both print per point the runs clean (exit 0,
zero late claims, zero divergences) and failed, late claims, divergences, the slowest dispatcher
call and the claim delivery p50/p99/max over every run's claims.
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
        "slowest_dispatcher_call_cpu_ms": round(max(d["calls"].get("max_cpu_s", 0.0) for d in docs.values()) * 1e3, 1)
        if docs
        else None,
    }


def _one_way(docs: list[dict[str, Any]]) -> list[float]:
    """One-way claim deliveries (ms): receive minus send on the machine's one clock, per (claim, receiver)."""
    sent: dict[str, float] = {}
    for d in docs:
        for seq, t in d["claim_wall"]["sent"].items():
            sent[f"{d['agent']}:{seq}"] = t
    return [(t - sent[key]) * 1e3 for d in docs for key, t in d["claim_wall"]["received"].items() if key in sent]


def _run(args: argparse.Namespace, rate: float | None, settle_ms: float, seed: int) -> tuple[dict[str, Any], list[float]]:
    """One launch of ``args.plan``; its row, and its claim deliveries (ms)."""
    tmp = Path(tempfile.mkdtemp(prefix="chaski-bench-"))
    extra = ["--settle-ms", str(settle_ms), "--seed", str(seed), "--loss-timeout", str(args.loss_timeout), "--heartbeat", "1"]
    extra += [] if rate is None else ["--rate", str(rate)]
    code, wall = _launch(Path(args.plan), tmp, *extra)
    docs = [json.loads(p.read_text()) for p in tmp.glob("*.trace.json")]
    summary = json.loads((tmp / "launch.json").read_text()) if (tmp / "launch.json").is_file() else {}
    late = sum(d["stats"]["late_claims"] for d in docs)
    div = sum(d["stats"]["divergences"] for d in docs)
    row = {
        "rate": rate or 1.0,
        "clock": "wall" if rate is None else "/clock",
        "settle_ms": settle_ms,
        "seed": seed,
        "ok": code == 0,
        "clean": code == 0 and late == 0 and div == 0,
        "wall_s": round(wall, 1),
        "late_claims": late,
        "divergences": div,
        "slowest_call_ms": round(max((d["calls"]["max_wall_s"] for d in docs), default=0) * 1e3, 1),
        "slowest_call_cpu_ms": round(max((d["calls"].get("max_cpu_s", 0.0) for d in docs), default=0) * 1e3, 1),
        # the dispatcher's own bound (calls no pass of the garbage collector landed in), and the collector's
        "slowest_call_cpu_no_gc_ms": round(max((d["calls"].get("max_cpu_no_gc_s", 0.0) for d in docs), default=0) * 1e3, 1),
        "gc_calls": sum(d["calls"].get("gc_calls", 0) for d in docs),
        "most_gc_in_a_call_ms": round(max((d["calls"].get("max_gc_s", 0.0) for d in docs), default=0) * 1e3, 1),
        "late_wakes": sum(d["calls"].get("late_wakes", 0) for d in docs),
        "reason": "; ".join(summary.get("reasons", []))[:400] or None,
        "out": str(tmp),
    }
    print(json.dumps(row), file=sys.stderr, flush=True)
    return row, _one_way(docs)


def _summary(rows: list[dict[str, Any]], one_way: list[float]) -> dict[str, Any]:
    return {
        "runs": len(rows),
        "clean": sum(r["clean"] for r in rows),
        "failed": sum(not r["ok"] for r in rows),
        "late_claims": sum(r["late_claims"] for r in rows),
        "divergences": sum(r["divergences"] for r in rows),
        "slowest_call_ms": max((r["slowest_call_ms"] for r in rows), default=None),
        "slowest_call_cpu_ms": max((r["slowest_call_cpu_ms"] for r in rows), default=None),
        "deliveries": len(one_way),
        "delivery_p50_ms": round(statistics.median(one_way), 3) if one_way else None,
        "delivery_p99_ms": round(_pct(one_way, 0.99), 3) if one_way else None,
        "delivery_max_ms": round(max(one_way), 3) if one_way else None,
        "reasons": sorted({r["reason"] for r in rows if r["reason"]}),
    }


def _sweep(args: argparse.Namespace, points: list[tuple[float | None, float]]) -> dict[str, Any]:
    """``args.runs`` runs at each (rate, D), stopping a point at its first unclean run with ``--stop-on-fail``."""
    groups = []
    for rate, settle_ms in points:
        rows, one_way = [], []
        for run in range(args.runs):
            row, ow = _run(args, rate, settle_ms, args.seed0 + run)
            rows.append(row)
            one_way += ow
            if args.stop_on_fail and not row["clean"]:
                break
        head = {"rate": rate or 1.0, "clock": "wall" if rate is None else "/clock", "settle_ms": settle_ms}
        groups.append({**head, **_summary(rows, one_way), "rows": rows})
        g = groups[-1]
        print(
            f"rate {g['rate']:g} ({g['clock']}), D = {settle_ms:g} ms: {g['clean']}/{g['runs']} clean, {g['failed']} failed, "
            f"late claims {g['late_claims']}, divergences {g['divergences']}, slowest call {g['slowest_call_ms']} ms "
            f"({g['slowest_call_cpu_ms']} ms CPU), "
            f"claim delivery p50/p99/max {g['delivery_p50_ms']}/{g['delivery_p99_ms']}/{g['delivery_max_ms']} ms "
            f"({g['deliveries']})",
            file=sys.stderr,
            flush=True,
        )
    return {"plan": args.plan, "loss_timeout": args.loss_timeout, "groups": groups}


def rates(args: argparse.Namespace) -> dict[str, Any]:
    return _sweep(args, [(rate, args.settle_ms) for rate in args.rates])


def settle(args: argparse.Namespace) -> dict[str, Any]:
    return _sweep(args, [(args.rate, d) for d in args.settle_ms])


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
    ra.add_argument("--settle-ms", type=float, default=2000.0)
    se = sub.add_parser("settle")
    se.add_argument("plan")
    se.add_argument("--settle-ms", type=float, nargs="+", default=[500, 200, 100, 50])
    se.add_argument("--rate", type=float, help="through a /clock process at this rate (default: real time on the wall clock)")
    for sp in (ra, se):
        sp.add_argument("--runs", type=int, default=1, help="runs per point (seeds seed0, seed0 + 1, ...)")
        sp.add_argument("--seed0", type=int, default=0)
        sp.add_argument("--loss-timeout", type=float, default=20.0)
        sp.add_argument("--stop-on-fail", action="store_true", help="leave a point at its first unclean run")
    args = ap.parse_args(argv)
    result = {"latency": latency, "rates": rates, "settle": settle}[args.cmd](args)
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
