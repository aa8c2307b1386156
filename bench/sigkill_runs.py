"""The SIGKILL run, repeated: how often the survivors complete, and who was claimed lost.

Runs ``chaski launch plans/three_agents.yaml --rate 1 --settle-ms 400 --loss-timeout 1.5
--lose c@survey.end`` N times (one at a time, each on a free domain) and reports, per run, the
verdict, every loss claim the agents logged, the clock's pauses and slow publishes, and the longest
executor spin. A live agent claimed lost (a or b) is the failure this counts.

    nice .venv/bin/python bench/sigkill_runs.py --runs 12 [--out bench/results/sigkill_runs.json]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PLAN = ROOT / "plans" / "three_agents.yaml"


@dataclass
class Run:
    ok: bool
    loss_claims: list[str]
    live_agent_claimed_lost: bool
    clock_pauses_s: list[float]
    slow_clock_publishes_ms: list[int]
    longest_spin_over_250_ms_s: float


def one(out: Path, cache: Path, loss_timeout: float) -> Run:
    argv = [sys.executable, "-m", "chaski_ros.launch", str(PLAN), "--out", str(out), "--cache-dir", str(cache), "--quiet"]
    argv += ["--rate", "1", "--settle-ms", "400", "--loss-timeout", str(loss_timeout), "--lose", "c@survey.end"]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=300, check=False)
    claims = []
    held = 0.0
    for log in sorted(out.glob("agent_*.log")):
        text = log.read_text()
        claims += [f"{log.stem[6:]} claims {m}" for m in re.findall(r"claiming (\w+) lost at", text)]
        held = max([held, *(float(x) / 1e3 for x in re.findall(r"executor was held (\d+) ms", text))])
    clock = (out / "clock.log").read_text() if (out / "clock.log").is_file() else ""
    return Run(
        ok=proc.returncode == 0,
        loss_claims=claims,
        live_agent_claimed_lost=any(not c.endswith(" c") for c in claims),
        clock_pauses_s=[float(x) for x in re.findall(r"a tick came ([0-9.]+) s late", clock)],
        slow_clock_publishes_ms=[int(x) for x in re.findall(r"publishing /clock took (\d+) ms", clock)],
        longest_spin_over_250_ms_s=held,
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--loss-timeout", type=float, default=1.5)
    ap.add_argument("--out", help="write the per-run results here (JSON)")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="sigkill_runs_"))
    runs: list[Run] = []
    for i in range(args.runs):
        r = one(work / f"run{i}", work / "cache", args.loss_timeout)
        runs.append(r)
        print(json.dumps({"run": i, **asdict(r)}), flush=True)
    summary = {
        "runs": len(runs),
        "completed": sum(r.ok for r in runs),
        "live_agent_claimed_lost": sum(r.live_agent_claimed_lost for r in runs),
        "runs_with_a_clock_pause": sum(bool(r.clock_pauses_s) for r in runs),
        "longest_clock_pause_s": max((p for r in runs for p in r.clock_pauses_s), default=0.0),
        "logs": str(work),
    }
    print(json.dumps(summary, indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps({**summary, "per_run": [asdict(r) for r in runs]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
