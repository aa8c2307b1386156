"""Slices: a call's work cut into bounded steps, so that no single dispatcher call is long.

On a real-time node a call longer than the settle interval makes claims late, and holds every
message and robot report behind it. So the work a call starts (``Dispatcher.tick``: resolve the
claims due, watch the peers and the deadlines, decide what to claim) is a generator of *steps*
(``Steps``): it yields between the pieces that each go over the candidates (a grant test, an
execution, the D-aware update, a promise, an option). The parts count the work they do in array
entries (``ExecutionState.spend``: about one event row per candidate for each such piece), a
count and not a clock, so where a call stops depends on the calls alone. A call runs steps until
it has spent ``WORK_SLICE`` (a millisecond or two) and returns with ``wake_at`` at its own time:
call again at once. The next call goes on where it stopped. The D-aware update, the largest
piece and the one whose cost is least known before it runs (its rounds), gets a call of its own
(``ALONE``).

Decisions do not depend on where the calls stop. The steps run in the order the one long call
ran them, over the same state: an input that comes while work is left (a message, a robot done)
is only queued (``Slices.inbox``) and taken, in the order it came, once that work is over, as a
node's executor would have held it behind one long call. Only what a steps reads first is ever
moved between steps (the D-aware update right before the promise that reads it first): the same
state, hence the same bits. A driver that calls again at once whenever ``wake_at`` is the call's
own time, with nothing in between (``chaski_core.sim``), gets the outputs of the one long call,
message for message, spread over several calls.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Generator
from typing import Any, TypeVar

from .common import Output

__all__ = ["ALONE", "WORK_SLICE", "Steps", "drain", "Slices"]

#: the work one call does before it returns, in array entries gone through (``ExecutionState.spend``):
#: a millisecond or two; a call always does at least one step. None: calls are not cut (each does
#: all of its work, as before the slices)
WORK_SLICE: int | None = 300_000
#: what a step yields before a piece of work that gets a call of its own: a D-aware update, the
#: largest piece there is, whose cost (its rounds) is not known before it runs
ALONE = "alone"

R = TypeVar("R")
#: a piece of work cut into steps: yields between them (None, or ``ALONE`` before a step that
#: gets a call of its own), returns its result at the end
Steps = Generator[str | None, None, R]


def drain(steps: Steps[R]) -> R:
    """Run ``steps`` to the end in one go (where nobody waits on the call) and return the result."""
    while True:
        try:
            next(steps)
        except StopIteration as end:
            result: R = end.value
            return result


class Slices:
    """The work left of the call that began it, what it has produced so far, and the inputs
    queued behind it; run a slice at a time (``run``) against a work counter."""

    def __init__(self) -> None:
        self.work: Steps[None] | None = None
        self._alone = False  # the next step gets a call of its own (``ALONE``)
        #: the time of the tick the work is (or, once over, was) of
        self.began: float | None = None
        #: what the work produced and no call has returned yet: messages, commands, its wake-up
        self.sink = Output()
        #: inputs that came while work was left, in their order: (kind, payload)
        self.inbox: deque[tuple[str, Any]] = deque()

    def begin(self, work: Steps[None], now: float) -> None:
        """Take up ``work``, the work of a tick at ``now``."""
        self.work, self.began = work, now

    def late(self, now: float) -> bool:
        """Whether the work just over was of a tick before ``now`` (a call at ``now`` finished it):
        what fell due in between (a claim, a deadline, a heartbeat) needs a tick at ``now``. Asked
        once per work: it forgets the work."""
        began, self.began = self.began, None
        return began is not None and began < now

    @property
    def busy(self) -> bool:
        """Whether the dispatcher must be called again at once: work is left, or inputs wait."""
        return self.work is not None or bool(self.inbox)

    def run(self, out: Output, spent: Callable[[], int] | None) -> None:
        """Run steps of the work until ``spent()`` (the work counter) has grown by ``WORK_SLICE`` or
        the work is over (``spent`` or ``WORK_SLICE`` None: to the end), and hand what it produced to ``out``."""
        work = self.work
        budget = WORK_SLICE if spent is not None else None
        if work is not None:
            start = spent() if spent is not None else 0
            alone, self._alone = self._alone, False
            while True:
                try:
                    said = next(work)
                except StopIteration:
                    self.work = None
                    break
                if budget is None or spent is None:
                    continue
                if said == ALONE:
                    self._alone = True  # the next call runs the next step, and it alone
                    break
                if alone:
                    break  # the step of its own has run
                if spent() - start >= budget:
                    break
        # emptied in place: the work writes to this very object from one call to the next
        sink = self.sink
        out.messages += sink.messages
        out.commands += sink.commands
        if sink.wake_at is not None:
            out.wake_at = sink.wake_at if out.wake_at is None else min(out.wake_at, sink.wake_at)
        sink.messages.clear()
        sink.commands.clear()
        sink.wake_at = None
