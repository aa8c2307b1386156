"""The restart path: what an agent hears before it dispatches, and whether a restarted one resumes.

An agent that adopts an epoch less than D away has joined a running team (a restart). It recovers
the history from the executions and loss claims every live agent keeps (transient-local). Once every
peer topic is matched it waits 2 D more of plan time (and half a second of wall time): every
execution for times up to now - D has arrived by then, and every claim for a later time was sent
after the matching, so it was heard (the settle assumption). It then resumes as a dispatcher
(``Dispatcher.resume``) unless a loss claim names it or the recovered history cannot be applied; in
those cases it stays an observer, and says why. If its robot was mid-activity when it died, the
resumed agent sends the robot that goal again (``Dispatcher.robot_goal``), which re-attaches to it.

An observer keeps the executions it hears (``Observer``) until the history is whole or every
peer is over. Whether the team's run has completed, and since when, is ``TeamEnd``'s: a restart
that finds it completed observes at once, and then has the join's allowance to hear the whole
history (a team that failed is joined as before: the dispatcher's own verdict says why). No rclpy here: the node feeds messages in and acts on what comes out.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

from chaski_core import protocol as p
from chaski_core.dispatch import refuting_execution

from .join import PeerWord

__all__ = ["OVER", "Rejoin", "RejoinStep", "Observer", "TeamEnd"]

#: The states in which a peer has nothing more to say.
OVER = ("done", "failed", "stopped")


@dataclass(frozen=True)
class RejoinStep:
    """Wait (both empty), stay an observer because ``observe``, or ``resume`` now."""

    observe: str | None = None
    resume: bool = False


class Rejoin:
    """The messages heard before dispatching, and the timing of a restarted agent's resume."""

    def __init__(self, agent: str, settle: float) -> None:
        self.agent = agent
        self.settle = settle
        self.buffer: list[tuple[float, p.Message]] = []  # (wall time heard, message)
        self.matched_at: tuple[float, float] | None = None  # plan and wall time the peers were matched
        self.resumed = False

    def hold(self, msg: p.Message, wall: float) -> None:
        self.buffer.append((wall, msg))

    def take(self) -> list[p.Message]:
        """Everything held, in the order heard; the buffer is emptied."""
        held, self.buffer = self.buffer, []
        return [m for _, m in held]

    def lost_claim(self) -> p.LossClaim | None:
        """The first loss claim naming this agent heard, of those its own executions held in the
        buffer do not refute (``refuting_execution``, as every dispatcher resolves them)."""
        done = {m.event: (m.time, m.agent) for _, m in self.buffer if isinstance(m, p.Execution)}
        mine = [
            m
            for _, m in self.buffer
            if isinstance(m, p.LossClaim) and m.lost == self.agent and refuting_execution(m, done, self.settle) is None
        ]
        return min(mine, key=lambda m: m.time) if mine else None

    def step(self, plan_now: float, wall: float, matched: Callable[[], bool]) -> RejoinStep:
        lost = self.lost_claim()
        if lost is not None:
            return RejoinStep(observe=f"declared lost at {lost.time:.3f} (claimed by {lost.sender}) before this restart")
        if self.matched_at is None:
            if matched():
                self.matched_at = (plan_now, wall)
            return RejoinStep()
        if plan_now < self.matched_at[0] + 2 * self.settle + 1e-3 or wall < self.matched_at[1] + 0.5:
            return RejoinStep()
        return RejoinStep(resume=True)

    def split(self, through: float) -> tuple[list[p.Message], list[p.Message]]:
        """The recovered history (executions and loss claims up to ``through``) and the rest, heard
        since; the buffer is emptied."""
        held = self.take()

        def settled(m: p.Message) -> bool:
            return isinstance(m, (p.Execution, p.LossClaim)) and m.time <= through

        return [m for m in held if settled(m)], [m for m in held if not settled(m)]


class Observer:
    """The history as an observer hears it: each event's first execution."""

    def __init__(self, n_events: int) -> None:
        self.n_events = n_events
        self.events: dict[str, tuple[float, str]] = {}

    def take_in(self, history: dict[str, tuple[float, str]], held: Iterable[p.Message]) -> None:
        self.events.update(history)
        for msg in held:
            if isinstance(msg, p.Execution):
                self.events.setdefault(msg.event, (msg.time, msg.agent))

    def heard(self, msg: p.Execution) -> bool:
        """Keep an execution; True if its event is new."""
        if msg.event in self.events:
            return False
        self.events[msg.event] = (msg.time, msg.agent)
        return True

    def over(self, peers: Sequence[PeerWord]) -> bool:
        """The history is whole, or every peer is over and every execution they applied was heard.

        A peer's status and its last executions travel on different topics, in no fixed order: a
        peer can be heard "done" before its last executions arrive.
        """
        if len(self.events) == self.n_events:
            return True
        return bool(peers) and all(w.state in OVER for w in peers) and len(self.events) >= max(w.executed for w in peers)


class TeamEnd:
    """Whether the team's run has completed as this agent hears it, and since when (wall time)."""

    def __init__(self, agent: str, agents: frozenset[str]) -> None:
        self.peers = agents - {agent}
        self.since: float | None = None

    def over(self, words: Mapping[str, PeerWord], wall: float) -> bool:
        """Every peer of the plan heard, each saying its run is over, one at least done (one peer
        heard over while another has not spoken proves nothing: the other may still dispatch)."""
        if not self.peers or not set(words) >= self.peers or any(words[a].state not in OVER for a in self.peers):
            return False
        if not any(words[a].state == "done" for a in self.peers):
            return False
        if self.since is None:
            self.since = wall
        return True

    def overdue(self, wall: float, limit: float) -> bool:
        """Seen over for longer than ``limit`` wall seconds (the history should have come by then)."""
        return self.since is not None and wall - self.since > limit
