"""Two live agents that declare each other lost: what a team does when both stall at once.

    .venv/bin/python bench/mutual_loss.py [--stall 3] [--loss-timeout 1] [--runs 1]

A two-agent plan in which either agent can do either activity (so each could finish alone) runs
with ``chaski launch`` at real time (wall clock). Once a1 and a2 have ended (a3, which either agent
may do, waits 3 s more), both agent processes are SIGSTOPped for ``--stall`` seconds, longer than the loss timeout, and continued: as a
machine that paused, or a system clock stepped forward, does to a whole team. Each then finds the
other silent for longer than the loss timeout. The script reports per run what each agent logged
(loss claims made and heard), whether each completed, whether their histories agree, and the
launch's verdict. Results are printed as JSON and written under bench/results/.

The rule (chaski_core.dispatch.claims): of crossing loss claims the first in the common order
stands, a later one by the agent it declared lost is void, and that agent observes the rest of
the run, also when the claim naming it came later than D. Before it (2026-12-15), both agents
finished alone and did a3 twice. Where the agents resume a few ms apart, one may claim a3 before
the other's claim that it is lost comes: that claim is void (``refuting_execution``), and both
finish as dispatchers; before 2026-12-24 it stranded a3 and the plan failed.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent

__all__ = ["PLAN", "main"]

#: Both agents are stopped once these are executed: in the 3 s before a3 may start, no activity runs.
ENDS = ("a1.end", "a2.end")

PLAN: dict[str, Any] = yaml.safe_load((ROOT / "plans" / "either_does_either.yaml").read_text())


def _pids(domain: int, module: str) -> list[int]:
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if f"ROS_DOMAIN_ID={domain}".encode() in env and module.encode() in cmd:
            found.append(int(pid))
    return found


def one_run(args: argparse.Namespace, seed: int) -> dict[str, Any]:
    from chaski_ros.launch import claim_domain

    tmp = Path(tempfile.mkdtemp(prefix="chaski-mutual-"))
    plan = tmp / "plan.yaml"
    plan.write_text(yaml.safe_dump(PLAN))
    domain, lock = claim_domain()
    argv = [sys.executable, "-m", "chaski_ros.launch", str(plan), "--out", str(tmp / "out"), "--quiet", "--domain", str(domain)]
    argv += ["--settle-ms", str(args.settle_ms), "--loss-timeout", str(args.loss_timeout), "--heartbeat", "0.25"]
    argv += ["--seed", str(seed)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    stopped: list[int] = []
    try:
        log = tmp / "out" / "agent_left.log"
        end = time.monotonic() + 120
        while time.monotonic() < end and not (log.is_file() and all(f"executed {e}" in log.read_text() for e in ENDS)):
            time.sleep(0.05)
        stopped = _pids(domain, "chaski_ros.agent")
        for pid in stopped:
            os.kill(pid, signal.SIGSTOP)
        time.sleep(args.stall)
        for pid in stopped:
            os.kill(pid, signal.SIGCONT)
        stopped = []
        proc.communicate(timeout=300)
    finally:
        for pid in stopped:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGCONT)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=30)
        lock.close()
    out = tmp / "out"
    docs = {
        a: json.loads((out / f"{a}.trace.json").read_text()) for a in ("left", "right") if (out / f"{a}.trace.json").is_file()
    }
    logs = {a: (out / f"agent_{a}.log").read_text() for a in ("left", "right") if (out / f"agent_{a}.log").is_file()}
    summary = json.loads((out / "launch.json").read_text()) if (out / "launch.json").is_file() else {}
    return {
        "seed": seed,
        "launch_exit": proc.returncode,
        "launch_reasons": summary.get("reasons"),
        "agents": {
            a: {
                "completed": d.get("completed"),
                "reason": d.get("reason"),
                "claimed_lost": [ln.split("claiming ", 1)[1].split(":")[0] for ln in logs[a].splitlines() if "claiming " in ln],
                "heard_claims": [ln.split("]: ", 1)[1] for ln in logs[a].splitlines() if " claims " in ln and " lost at " in ln],
                "events": {
                    e: [round(v["time"], 3), v["agent"]] for e, v in sorted(d["events"].items(), key=lambda kv: kv[1]["time"])
                },
            }
            for a, d in docs.items()
        },
        "histories_agree": len(docs) == 2 and docs["left"]["events"] == docs["right"]["events"],
        "out": str(out),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stall", type=float, default=3.0, help="wall seconds both agents are stopped (default 3)")
    ap.add_argument("--loss-timeout", type=float, default=1.0)
    ap.add_argument("--settle-ms", type=float, default=200.0)
    ap.add_argument("--runs", type=int, default=1)
    args = ap.parse_args(argv)
    rows = []
    for run in range(args.runs):
        rows.append(one_run(args, run))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    result = {"what": __doc__.splitlines()[0], "stall_s": args.stall, "loss_timeout": args.loss_timeout, "runs": rows}
    print(json.dumps(result, indent=1))
    path = ROOT / "bench" / "results" / f"mutual_loss_{time.strftime('%Y%m%d_%H%M%S')}.json"
    path.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
