"""The clock process: publishes /clock R times faster than real time (``chaski clock --rate R``).

Sim time starts at ``--start`` seconds and advances ``rate`` seconds per wall second, published every
``--period-ms`` of wall time; every node of the team runs with ``use_sim_time``.
"""

from __future__ import annotations

import argparse
import sys
import time as _wall

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from . import qos, topics
from .convert import time_msg
from .spin import spin_until

__all__ = ["ClockNode", "main"]


class ClockNode(Node):
    def __init__(self, rate: float, start: float, period: float) -> None:
        super().__init__("clock")
        self.rate, self.start = rate, start
        self.t0 = _wall.monotonic()
        self.pub = self.create_publisher(Clock, topics.CLOCK, qos.clock())
        self.create_timer(period, self._tick)

    def sim_ns(self) -> int:
        return round((self.start + self.rate * (_wall.monotonic() - self.t0)) * 1e9)

    def _tick(self) -> None:
        self.pub.publish(Clock(clock=time_msg(self.sim_ns())))

    def begin(self) -> int:
        return 0

    def stop(self, why: str) -> None:
        pass

    def exit_code(self) -> int:
        return 0

    def should_exit(self) -> bool:
        return False


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="chaski clock", description="publish /clock faster than real time")
    ap.add_argument("--rate", type=float, default=1.0)
    ap.add_argument("--start", type=float, default=1.0, help="sim time at start, s (default 1)")
    ap.add_argument("--period-ms", type=float, default=10.0, help="wall time between /clock messages (default 10)")
    args = ap.parse_args(argv)
    if args.rate <= 0 or args.period_ms <= 0:
        ap.error("--rate and --period-ms must be > 0")
    rclpy.init(args=["chaski_clock"], signal_handler_options=SignalHandlerOptions.NO)
    return spin_until(lambda: ClockNode(args.rate, args.start, args.period_ms / 1000.0))


if __name__ == "__main__":
    sys.exit(main())
