"""The agent's side of its robot: ``ExecuteActivity`` goals, their results and aborts, window updates.

A ``StartActivity`` command becomes a goal (activity, epoch, start time, finish window) on
``<agent>/execute_activity``; a ``FinishWindow`` command goes on ``<agent>/finish_window``. A
succeeded goal is reported to the node (``on_done``, which tells the dispatcher); a rejected or
aborted one, or one whose status says it is over while its result never comes, is noted and
reported (``on_failed``). The goal is cancelled when the plan fails or the node stops; a goal with
no answer inside its window is noted when the plan ends, with what of it came back and when (the
goal's response, its statuses, its feedback), so a lost answer can be told from a silent robot.
"""

from __future__ import annotations

import math
import time as _wall
from collections.abc import Callable
from typing import Any

from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.node import Node
from rclpy.task import Future

from chaski_core import protocol as p
from chaski_msgs_py.action import ExecuteActivity
from chaski_msgs_py.msg import FinishWindow

from . import qos, topics
from .convert import PROTOCOL_VERSION, time_msg

__all__ = ["RobotLink"]


class RobotLink:
    """The action client of one agent's robot, the goal it runs and what went wrong with its goals."""

    def __init__(
        self,
        node: Node,
        agent: str,
        plan_hash: str,
        epoch_ns: Callable[[], int],
        live: Callable[[], bool],
        on_done: Callable[[str], None],
        on_failed: Callable[[str, str], None],
    ) -> None:
        """``live`` says results still matter (the node dispatches); ``on_done(activity)`` and
        ``on_failed(activity, why)`` are called with the robot's word."""
        self.node = node
        self.agent = agent
        self.plan_hash = plan_hash
        self.epoch_ns, self.live, self.on_done, self.on_failed = epoch_ns, live, on_done, on_failed
        self.client = ActionClient(node, ExecuteActivity, topics.execute_activity(agent))
        self.window_pub = node.create_publisher(FinishWindow, topics.finish_window(agent), qos.finish_window())
        self.handle: Any = None
        self.activity: str | None = None
        self.window: tuple[float, float] | None = None
        self.notes: dict[str, str] = {}  # activity -> what went wrong
        self.result_wait: tuple[str, Any, Any, float] | None = None
        self.retries = 0  # results taken from the goal status
        self.status_seen: dict[str, float] = {}
        self.results_seen: set[str] = set()
        self.heard: dict[str, float] = {}  # what came back from the robot -> wall time it was last heard

    def server_ready(self) -> bool:
        return bool(self.client.server_is_ready())

    def destroy(self) -> None:
        self.node.destroy_publisher(self.window_pub)
        self.client.destroy()

    def command(self, cmd: p.Command) -> None:
        if isinstance(cmd, p.StartActivity):
            if cmd.finish_lo == cmd.time and cmd.finish_hi == cmd.time:
                return  # instantaneous: begun and finished at one instant, nothing for the robot to do
            goal = ExecuteActivity.Goal()
            goal.protocol_version = PROTOCOL_VERSION
            goal.plan_hash = self.plan_hash
            goal.agent = self.agent
            goal.activity = cmd.activity
            goal.epoch = time_msg(self.epoch_ns())
            goal.start_time = cmd.time
            goal.finish_lo = cmd.finish_lo
            goal.finish_hi = cmd.finish_hi if math.isfinite(cmd.finish_hi) else 1e300
            self.node.get_logger().info(f"robot: start {cmd.activity}, finish in [{cmd.finish_lo:.3f}, {cmd.finish_hi:.3f}]")
            self.activity = cmd.activity
            self.window = (cmd.finish_lo, cmd.finish_hi)
            self.heard = {"goal sent": _wall.monotonic()}
            fut = self.client.send_goal_async(goal, feedback_callback=self._feedback)
            fut.add_done_callback(lambda f, a=cmd.activity: self._goal_response(a, f))
        elif isinstance(cmd, p.FinishWindow):
            w = FinishWindow()
            w.protocol_version = PROTOCOL_VERSION
            w.plan_hash = self.plan_hash
            w.agent = self.agent
            w.activity = cmd.activity
            w.lo, w.hi = cmd.lo, cmd.hi if math.isfinite(cmd.hi) else 1e300
            if self.activity == cmd.activity:
                self.window = (cmd.lo, cmd.hi)
            self.window_pub.publish(w)
        elif isinstance(cmd, p.EndActivity) and self.activity == cmd.activity:
            self.activity = None
            self.handle = None

    def _feedback(self, _msg: Any) -> None:
        self.heard["feedback"] = _wall.monotonic()

    def _goal_response(self, activity: str, fut: Any) -> None:
        handle = fut.result()
        self.heard["goal response"] = _wall.monotonic()
        if handle is None or not handle.accepted:
            self._failed(activity, "the robot rejected the goal")
            return
        if self.activity == activity:
            self.handle = handle
        res = handle.get_result_async()
        self.result_wait = (activity, handle, res, _wall.monotonic())
        res.add_done_callback(lambda f: self._goal_result(activity, f))

    def watchdog(self) -> None:
        """Go by the goal's status when its result does not come.

        Under load the result's service response can be lost (the server's response writer has not
        yet discovered this client's reader; also ros2/rclpy#1123); the action's status topic still
        says the goal succeeded or aborted, and that is the action protocol's own word for it.
        """
        if self.result_wait is None:
            return
        activity, handle, fut, _asked = self.result_wait
        if handle.status != GoalStatus.STATUS_ACCEPTED and f"status {handle.status}" not in self.heard:
            self.heard[f"status {handle.status}"] = _wall.monotonic()
        terminal = handle.status in (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_ABORTED)
        if fut.done():
            self.result_wait = None
        elif terminal and self.status_seen.setdefault(activity, _wall.monotonic()) < _wall.monotonic() - 0.1:
            self.retries += 1
            self.result_wait = None
            self.node.get_logger().warning(
                f"robot: {activity} is over by its status, its result did not come; going by the status"
            )
            done = Future()
            res = ExecuteActivity.Impl.GetResultService.Response()
            res.status = handle.status
            res.result.success = handle.status == GoalStatus.STATUS_SUCCEEDED
            res.result.message = "" if res.result.success else "aborted (by the goal status; no result received)"
            done.set_result(res)
            self._goal_result(activity, done)

    def _goal_result(self, activity: str, fut: Any) -> None:
        res = fut.result()
        if not self.live() or activity in self.results_seen:
            return
        self.results_seen.add(activity)
        self.result_wait = None
        if res.status == GoalStatus.STATUS_SUCCEEDED and res.result.success:
            self.on_done(activity)
        elif res.status == GoalStatus.STATUS_CANCELED:
            return
        else:
            self._failed(activity, res.result.message or f"goal ended with status {res.status}")

    def _failed(self, activity: str, why: str) -> None:
        self.notes[activity] = why
        self.on_failed(activity, why)

    def note_overdue(self, now: float) -> None:
        """At the plan's end: the running goal, if its window closed before ``now``, had no answer."""
        hi = self.window[1] if self.window else math.inf
        if self.activity is not None and self.activity not in self.notes and now > hi:
            self.notes[self.activity] = (
                f"no answer from the robot inside its finish window (due by {hi:.3f}; {self.last_heard()})"
            )

    def last_heard(self) -> str:
        """What of the running goal came back from the robot, and how long ago (wall time): where an
        answer was lost, whether the goal's response, its status and its feedback came at all."""
        t = _wall.monotonic()
        heard = ", ".join(f"{what} {t - at:.2f} s ago" for what, at in self.heard.items())
        waiting = "" if self.result_wait is None else ", result still awaited"
        return f"heard: {heard or 'nothing'}{waiting}"

    def summary(self) -> str:
        return "; ".join(f"robot failed {a}: {w}" for a, w in self.notes.items())

    def cancel(self) -> None:
        if self.handle is not None:
            self.node.get_logger().info(f"cancelling the robot's goal {self.activity}")
            self.handle.cancel_goal_async()
            self.handle = None
