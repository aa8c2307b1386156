"""The robot action's re-attach convention: a goal sent again is the goal it repeats.

A restarted agent does not know its old incarnation's goal id, only what the goal said: the
activity, the epoch and the start time (``Dispatcher.robot_goal`` recovers them from the team's
history). A robot server that receives a goal equal to its running one on those three takes the
running job over for the new goal (the old goal ends aborted, superseded); equal to the last job
it ended, it answers with that outcome at once. The fake robot (``robot``) and the simulator
(``chaski_sim.node``) both keep it. No rclpy here.
"""

from __future__ import annotations

__all__ = ["GoalKey", "same_goal", "SUPERSEDED"]

#: What a goal says that identifies it: activity, epoch (ROS time, ns), start time (plan time, s).
GoalKey = tuple[str, int, float]

#: The result message of a goal whose job a repeat of it took over.
SUPERSEDED = "superseded: the same goal was sent again"


def same_goal(a: GoalKey, b: GoalKey) -> bool:
    """``b`` is ``a`` sent again (the start time read back from the history, within 1 ns)."""
    return a[0] == b[0] and a[1] == b[1] and abs(a[2] - b[2]) <= 1e-9
