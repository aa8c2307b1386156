"""The join and the epoch agreement: when an agent is ready, and the epoch every agent computes.

Every active agent publishes its status (transient-local) in state ``joining``. Once it has heard a
status with the same plan hash from every agent of the plan, every peer topic is matched by every
peer, and its robot's action server is up, it stamps ``ready_stamp`` with its ROS time and is
``ready``. When it holds the ready stamps of every agent, the epoch (plan time 0) is
``max(ready stamps) + start_lead``: every agent computes the same number from the same messages.
An agent whose join timeout passes first takes the maximum over the stamps it has (the missing
agents are then claimed lost by the dispatchers; with no stamp heard at all it stamps itself then,
and the peers timing out later adopt its epoch); one that has heard no peer at all by then gives
up, saying so (the team is not up, or its run is over and its processes are gone), rather than
wait forever. An agent that hears a status with an epoch already fixed adopts the earliest one it
hears.

No rclpy here: the node converts statuses into ``PeerWord`` and acts on each ``JoinStep``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

__all__ = ["epoch_rule", "PeerWord", "JoinStep", "Join"]


def epoch_rule(ready_stamps_ns: Sequence[int], start_lead: float) -> int:
    """The epoch (ROS time, ns) every agent computes from the same ready stamps."""
    return max(ready_stamps_ns) + round(start_lead * 1e9)


@dataclass(frozen=True)
class PeerWord:
    """What a peer's last status says: its state, its ready stamp and its epoch (ns; 0: none yet),
    and how many events it has executed."""

    state: str
    ready_ns: int
    epoch_ns: int
    executed: int = 0


@dataclass(frozen=True)
class JoinStep:
    """One step's outcome: this agent just stamped itself ready; the epoch is fixed (and why);
    the join timed out without these agents; or it gave up (``gave_up``: why)."""

    ready: bool = False
    epoch_ns: int | None = None
    why: str = ""
    missing: tuple[str, ...] = ()
    gave_up: str = ""


class Join:
    """One agent's view of the join: the peers' last words and its own ready stamp."""

    def __init__(self, agent: str, agents: frozenset[str], start_lead: float, join_timeout: float) -> None:
        self.agent = agent
        self.agents = agents
        self.start_lead = start_lead
        self.join_timeout = join_timeout
        self.peers: dict[str, PeerWord] = {}
        self.ready_ns = 0

    def heard(self, sender: str, word: PeerWord) -> None:
        self.peers[sender] = word

    def others(self) -> list[PeerWord]:
        return [w for a, w in self.peers.items() if a != self.agent]

    def epoch_conflict(self, epoch_ns: int) -> str | None:
        """Why the team cannot run on ``epoch_ns`` (ours): a peer fixed another epoch. Only two
        join timeouts passing within one status delivery of each other can do that; the plan times
        would differ, so the run stops, saying so, rather than dispatch on two clocks."""
        for a, w in sorted(self.peers.items()):
            if a != self.agent and w.epoch_ns > 0 and w.epoch_ns != epoch_ns:
                return (
                    f"two epochs in one team: ours at ROS time {epoch_ns * 1e-9:.9f}, {a}'s at {w.epoch_ns * 1e-9:.9f} "
                    "(two join timeouts at once, or agents of an earlier run of this plan still up on this domain "
                    "and namespace): start the team again"
                )
        return None

    def step(self, now_ns: int, matched: Callable[[], bool], waited: float) -> JoinStep:
        """At ROS time ``now_ns`` (> 0), ``waited`` wall seconds after activation; ``matched`` says
        every peer topic is matched by every peer and the robot's server is up (asked only when needed)."""
        fixed = [w.epoch_ns for w in self.peers.values() if w.epoch_ns > 0]
        if fixed:
            return JoinStep(epoch_ns=min(fixed), why="adopted from a peer")
        ready = False
        if not self.ready_ns and set(self.peers) >= self.agents - {self.agent} and matched():
            self.ready_ns = now_ns
            ready = True
        stamps = {a: w.ready_ns for a, w in self.peers.items() if w.ready_ns > 0}
        if self.ready_ns:
            stamps[self.agent] = self.ready_ns
        if set(stamps) >= self.agents:
            return JoinStep(ready, epoch_rule(list(stamps.values()), self.start_lead), "every agent ready")
        if waited > self.join_timeout and self.agents == {self.agent}:
            return JoinStep(gave_up=f"join timeout: the robot's action server was not up in {self.join_timeout:g} s")
        if waited > self.join_timeout and not self.others():
            peers = ", ".join(sorted(self.agents - {self.agent}))
            return JoinStep(
                gave_up=f"join timeout: no peer ({peers}) heard in {self.join_timeout:g} s: the team is not up, "
                "or its run is over and its agents have exited"
            )
        if waited > self.join_timeout:
            if not self.ready_ns:
                self.ready_ns = now_ns
                stamps[self.agent] = self.ready_ns
            missing = tuple(sorted(self.agents - set(stamps) - set(self.peers)))  # never heard
            return JoinStep(ready, epoch_rule(list(stamps.values()), self.start_lead), "join timeout", missing)
        return JoinStep(ready)
