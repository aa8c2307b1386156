"""How long /clock goes silent right after one of its subscribers' processes is SIGKILLed.

Starts ``chaski clock`` on an isolated domain, then, trial after trial, starts a victim process that
reads /clock the way an agent does (a node with ``use_sim_time`` and a ``FreshClock``: two
participants), waits until the victim hears /clock, SIGKILLs it, and records the longest wall-clock
gap between /clock messages heard here in the 4 s after the kill (the clock publishes every 10 ms).
With ``--range LOCALHOST`` (what ``chaski launch`` uses) rmw_fastrtps configures its own transports,
shared memory and UDP, and ignores ``FASTDDS_BUILTIN_TRANSPORTS``; with ``--range SUBNET`` Fast DDS's
built-in transports apply and ``--transports UDPv4`` leaves shared memory out.

    nice .venv/bin/python bench/clock_after_kill.py --trials 40 [--range SUBNET --transports UDPv4]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

VICTIM = """
import sys, time, rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from chaski_ros.fresh_clock import FreshClock
rclpy.init(args=[])
node = Node("victim", parameter_overrides=[Parameter("use_sim_time", value=True)])
fresh = FreshClock("victim")
while True:
    rclpy.spin_once(node, timeout_sec=0.05)
    if fresh.now_ns() > 0 and node.get_clock().now().nanoseconds > 0:
        print("hearing", flush=True)
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--transports", default="DEFAULT", help="FASTDDS_BUILTIN_TRANSPORTS for every process")
    ap.add_argument("--range", default="LOCALHOST", choices=["LOCALHOST", "SUBNET"], help="ROS_AUTOMATIC_DISCOVERY_RANGE")
    ap.add_argument("--out", help="write the per-trial gaps here (JSON)")
    args = ap.parse_args()

    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock

    from chaski_ros import qos, topics
    from chaski_ros.launch import claim_domain

    domain, lock = claim_domain()
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": args.range,
        "FASTDDS_BUILTIN_TRANSPORTS": args.transports,
    }
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_BUILTIN_TRANSPORTS")})
    logdir = Path(tempfile.mkdtemp(prefix="clock_after_kill_"))
    with open(logdir / "clock.log", "wb") as f:
        clock = subprocess.Popen([sys.executable, "-m", "chaski_ros.clock", "--rate", "1"], env=env, stdout=f, stderr=f)
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = Node("clock_watch")
    heard: list[float] = []
    node.create_subscription(Clock, topics.CLOCK, lambda _m: heard.append(time.monotonic()), qos.clock())
    gaps: list[float] = []
    victim: subprocess.Popen[bytes] | None = None
    try:
        for _ in range(args.trials):
            said = logdir / "victim.out"
            with open(said, "wb") as f:
                victim = subprocess.Popen([sys.executable, "-c", VICTIM], env=env, stdout=f, stderr=subprocess.DEVNULL)
            end = time.monotonic() + 30
            while time.monotonic() < end and "hearing" not in said.read_text():
                rclpy.spin_once(node, timeout_sec=0.05)
            t_kill = time.monotonic()
            victim.send_signal(signal.SIGKILL)
            victim.wait()
            while time.monotonic() < t_kill + 4.0:
                rclpy.spin_once(node, timeout_sec=0.01)
            window = [t for t in heard if t >= t_kill]
            gaps.append(max((b - a for a, b in zip([t_kill, *window], window, strict=False)), default=4.0))
            heard.clear()
    finally:
        if victim is not None and victim.poll() is None:
            victim.kill()
        clock.send_signal(signal.SIGINT)
        clock.wait(timeout=10)
        node.destroy_node()
        rclpy.try_shutdown()
        lock.close()
    slow = [line for line in (logdir / "clock.log").read_text().splitlines() if "publishing /clock took" in line]
    over = [g for g in gaps if g > 0.5]
    summary = {
        "transports": args.transports,
        "discovery_range": args.range,
        "trials": len(gaps),
        "max_gap_s": max(gaps),
        "median_gap_s": sorted(gaps)[len(gaps) // 2],
        "trials_with_gap_over_0.5_s": len(over),
        "slow_clock_publishes": slow,
        "gaps_s": [round(g, 3) for g in gaps],
    }
    print(json.dumps({k: v for k, v in summary.items() if k != "gaps_s"}, indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
