"""The clock process: publishes /clock R times faster than real time (``chaski clock --rate R``).

Sim time starts at ``--start`` seconds and advances ``rate`` seconds per wall second, published every
``--period-ms`` of wall time; every node of the team runs with ``use_sim_time``.

A stalled clock pauses sim time; it never jumps (``SimClock``). When a tick comes late (the process
was starved, or a publish blocked: Fast DDS was seen to hold a /clock publish for 1 s and then 2 s
right after a subscriber's process was SIGKILLed), sim time advances by at most ``max_step`` of
wall time. A jump would make every agent see every peer silent for the jump's length at once (no
heartbeat is sent in sim time that never passed), and a jump longer than the loss timeout made
the live agents claim each other lost.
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

__all__ = ["SimClock", "ClockNode", "main"]


class SimClock:
    """Sim time from wall time at ``rate``, each step capped at ``max_step`` seconds of wall time."""

    def __init__(self, rate: float, start: float, max_step: float, wall: float) -> None:
        self.rate, self.max_step = rate, max_step
        self.sim = start
        self.wall = wall
        self.paused = 0.0  # wall seconds the cap held back (sim time lags rate x wall by rate x this)

    def advance(self, wall: float) -> float:
        """Sim time (seconds) at wall time ``wall`` (monotonic, never before the last call)."""
        step = max(0.0, wall - self.wall)
        self.paused += max(0.0, step - self.max_step)
        self.sim += self.rate * min(step, self.max_step)
        self.wall = wall
        return self.sim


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
