"""The clock process: publishes /clock R times faster than real time (``chaski clock --rate R``).

Sim time starts at ``--start`` seconds and advances ``rate`` seconds per wall second, published every
``--period-ms`` of wall time; every node of the team runs with ``use_sim_time``.

A stalled clock pauses sim time; it never jumps (``chaski_ros.pace.SimClock``, the rule the
simulator follows too): when a tick comes late, sim time advances by at most ``max_step`` of wall
time.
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
from .pace import SimClock
from .spin import spin_until

__all__ = ["SimClock", "ClockNode", "main"]


class ClockNode(Node):
    def __init__(self, rate: float, start: float, period: float) -> None:
        super().__init__("clock")
        # a few periods: ordinary timer jitter passes, a stall becomes a pause
        self.clock = SimClock(rate, start, max_step=max(5 * period, 0.05), wall=_wall.monotonic())
        self.pub = self.create_publisher(Clock, topics.CLOCK, qos.clock())
        self.create_timer(period, self._tick)
        self.slow = 0

    def _tick(self) -> None:
        before = self.clock.paused
        ns = round(self.clock.advance(_wall.monotonic()) * 1e9)
        if self.clock.paused > before + 0.1:
            self.get_logger().warning(
                f"a tick came {self.clock.paused - before:.3f} s late: sim time paused, not jumped "
                f"(paused {self.clock.paused:.3f} s in all)"
            )
        w0 = _wall.monotonic()
        self.pub.publish(Clock(clock=time_msg(ns)))
        took = _wall.monotonic() - w0
        if took > 0.1:
            self.slow += 1
            self.get_logger().warning(f"publishing /clock took {took * 1e3:.0f} ms wall")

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
