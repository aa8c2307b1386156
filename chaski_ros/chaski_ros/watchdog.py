"""The bound on a run: no agent (and no ``chaski launch``) waits forever for a plan that cannot end.

The dispatcher fails on its own when a deadline passes or a needed agent is lost; this is the
agent's rule for the cases it does not see. Two limits, in plan time:

- The epoch. Its claim is due D before plan time 0 (the epoch is plan time 0 by the join's rule);
  a wake-up that comes too late for it leaves it unclaimable, and with every peer alive and
  heartbeating nothing else ends the run. By plan time ``D + loss_timeout`` any claim for it has
  been heard, or its sender was declared lost: if the epoch is still not executed, the run fails.
- The horizon. ``horizon(plan)`` bounds when the plan is over if it runs at all: its largest
  finite constraint bound, or every activity one after another at its longest, whichever is
  larger. An agent not finished by ``horizon + margin`` (margin: ``2 D + loss_timeout``) fails
  (an observer waiting for peers that never end, too).

No rclpy here: the node asks ``Watchdog.check`` at each step and acts on the reason it returns.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

from chaski_core.plan import Plan

__all__ = ["horizon", "Watchdog"]


def horizon(plan: Plan) -> float:
    """Plan time by which a run that goes at all is over (seconds after the epoch)."""
    total = sum(max(hi for _, hi in a.options.values()) for a in plan.activities)
    for c in plan.constraints:
        if math.isfinite(c.hi):
            total = max(total, c.hi)
    return total


@dataclass(frozen=True)
class Watchdog:
    """The two limits for one agent: ``epoch_by`` and ``over_by`` (plan time, seconds)."""

    epoch: str
    epoch_by: float
    over_by: float
    horizon: float

    @classmethod
    def of(cls, plan: Plan, settle: float, loss_timeout: float) -> Watchdog:
        h = horizon(plan)
        return cls(plan.epoch, settle + loss_timeout, h + 2 * settle + loss_timeout, h)

    def check(self, now: float, executed: Collection[str], n_events: int, dispatching: bool) -> str | None:
        """Why the run must stop at plan time ``now``, or None. ``dispatching``: the epoch rule
        applies (an observer or a recovering agent only has the horizon)."""
        if dispatching and self.epoch not in executed and now > self.epoch_by:
            return (
                f"watchdog: the epoch {self.epoch!r} was not executed by plan time {now:.3f} (its claim was due at "
                f"-D; limit {self.epoch_by:.3f}): no agent claimed it in time, the run cannot start"
            )
        if now > self.over_by:
            left = n_events - len(executed)
            return (
                f"watchdog: plan time {now:.3f} is past the plan's horizon {self.horizon:.3f} plus margin "
                f"({self.over_by:.3f}) and the run is not over ({left} of {n_events} events not executed)"
            )
        return None
