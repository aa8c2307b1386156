"""Sim time paced by wall time: the one rule every /clock source follows (no rclpy here).

``SimClock`` gives sim time ``rate`` times faster than wall time, each wall step capped at
``max_step``: a source that stalls (its process starved, a publish blocked: Fast DDS was seen to
hold a /clock publish for 1 s and then 2 s right after a subscriber's process was SIGKILLed)
pauses sim time; it never jumps, nor races ahead afterwards to catch up. A jump, or a catch-up
faster than the rate, would make every agent see every peer silent for that long at once (no
heartbeat is sent in sim time that never passed), and longer than the loss timeout made the live
agents claim each other lost. Users: the clock process (``chaski_ros.clock``) and the simulator
(``chaski_sim.node``), which steps its physics only up to ``SimClock``'s time.
"""

from __future__ import annotations

__all__ = ["SimClock"]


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

    def wait(self, sim: float) -> float:
        """Wall seconds until sim time reaches ``sim`` at the rate (0 if it has)."""
        return max(0.0, (sim - self.sim) / self.rate)
