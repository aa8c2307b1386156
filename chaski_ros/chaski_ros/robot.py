"""A fake robot behind the ExecuteActivity action (no physics): ``chaski robot --fake --agent left``.

It completes each goal at a seeded random plan time inside the commanded finish window, clear of its
last fifth so the result reaches the agent in time on a loaded machine (redrawn
inside a ``FinishWindow`` update that excludes it). ``--slow FACTOR`` stretches its durations (it
may then miss its window), ``--abort ACTIVITY`` aborts that goal when it would have finished, and
``--hang ACTIVITY`` never answers that goal (until cancelled). Plan time is the goal's epoch
subtracted from the node's ROS time (sim time with ``--use-sim-time``).

A goal sent again (a restarted agent re-attaching: ``reattach``) takes over the running job, whose
old goal is aborted as superseded; sent again after its job finished, it gets that outcome at once.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
from dataclasses import dataclass
from typing import Any

import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from chaski_msgs_py.action import ExecuteActivity
from chaski_msgs_py.msg import FinishWindow

from . import qos, topics
from .convert import PROTOCOL_VERSION, msg_ns
from .reattach import SUPERSEDED, GoalKey, same_goal
from .spin import spin_until

__all__ = ["FakeRobot", "main"]


@dataclass
class _Job:
    activity: str
    epoch_ns: int
    start: float
    finish: float
    done: Future
    handle: Any
    next_feedback: float = -math.inf
    ended_at: float | None = None  # plan time the job ended (set where it ends, in ``_step``)

    def key(self) -> GoalKey:
        return (self.activity, self.epoch_ns, self.start)


class FakeRobot(Node):
    """Serves ``<agent>/execute_activity``; one goal at a time, as one arm does one thing at a time
    (another goal while one runs is rejected, unless it is that goal sent again)."""

    def __init__(
        self, agent: str, namespace: str, seed: int, slow: float, abort: set[str], hang: set[str], overrides: list[Parameter]
    ) -> None:
        super().__init__(f"robot_{agent}", namespace=namespace, parameter_overrides=overrides)
        self.agent = agent
        self.rng = random.Random(f"{seed}:{agent}")
        self.slow, self.abort, self.hang = slow, abort, hang
        self.job: _Job | None = None
        self.last: tuple[GoalKey, float, str] | None = None  # the last job ended: key, when, outcome
        self.goals = 0
        self.server = ActionServer(
            self,
            ExecuteActivity,
            topics.execute_activity(agent),
            execute_callback=self._execute,
            goal_callback=self._on_goal,
            cancel_callback=lambda _h: CancelResponse.ACCEPT,
        )
        self.create_subscription(FinishWindow, topics.finish_window(agent), self._on_window, qos.finish_window())
        self.create_timer(0.005, self._step)

    def _plan_now(self, epoch_ns: int) -> float:
        return (self.get_clock().now().nanoseconds - epoch_ns) * 1e-9

    def _draw(self, start: float, lo: float, hi: float, now: float) -> float:
        lo = max(lo, now)
        # inside the window, clear of its last fifth: the result still has to reach the agent
        f = lo if not math.isfinite(hi) or hi >= 1e299 or hi <= lo else self.rng.uniform(lo, hi - 0.2 * (hi - lo))
        return start + (f - start) * self.slow

    def _on_goal(self, goal: Any) -> GoalResponse:
        if goal.protocol_version != PROTOCOL_VERSION or goal.agent != self.agent:
            self.get_logger().warning(f"rejecting a goal for {goal.agent!r} (protocol {goal.protocol_version})")
            return GoalResponse.REJECT
        job = self.job
        if job is not None and not same_goal(job.key(), (goal.activity, msg_ns(goal.epoch), goal.start_time)):
            # one arm does one thing at a time: the running job's goal would never be answered
            self.get_logger().warning(f"rejecting {goal.activity}: busy with {job.activity}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    async def _execute(self, handle: Any) -> Any:
        g = handle.request
        epoch = msg_ns(g.epoch)
        key = (g.activity, epoch, g.start_time)
        result = ExecuteActivity.Result()
        if self.last is not None and same_goal(self.last[0], key) and self.last[2] == "finished":
            # its job ended while nobody listened: the outcome it had, at once
            self.get_logger().info(f"goal {g.activity} sent again after its end at {self.last[1]:.3f}: that outcome")
            result.finish_time = self.last[1]
            return self._outcome(handle, g.activity, "finished", result)
        job = self.job
        if job is not None and same_goal(job.key(), key):
            job.handle = handle  # re-attached: the running job answers the new goal
            self.get_logger().info(f"goal {g.activity} sent again: re-attached to the running job (finish at {job.finish:.3f})")
            # the repeat carries the window last promised (an update the old agent sent may be lost)
            self._window_is(job, g.finish_lo, g.finish_hi)
        else:
            now = self._plan_now(epoch)
            finish = math.inf if g.activity in self.hang else self._draw(g.start_time, g.finish_lo, g.finish_hi, now)
            job = self.job = _Job(g.activity, epoch, g.start_time, finish, Future(), handle)
            self.goals += 1
            self.get_logger().info(
                f"goal {g.activity}: window [{g.finish_lo:.3f}, {g.finish_hi:.3f}], will finish at {finish:.3f}"
            )
        outcome = await job.done
        result.finish_time = self._plan_now(epoch) if job.ended_at is None else job.ended_at
        if job.handle is not handle:
            handle.abort()
            result.message = SUPERSEDED
            return result
        return self._outcome(handle, g.activity, outcome, result)

    def _outcome(self, handle: Any, activity: str, outcome: str, result: Any) -> Any:
        if outcome == "canceled":
            if handle.is_cancel_requested:
                handle.canceled()
            else:  # the robot itself is stopping (SIGINT/SIGTERM): the goal is not done
                handle.abort()
            result.message = "canceled"
        elif activity in self.abort:
            handle.abort()
            result.message = f"fake robot told to abort {activity}"
        else:
            handle.succeed()
            result.success = True
        self.get_logger().info(f"goal {activity}: {outcome} at {result.finish_time:.3f}")
        return result

    def _on_window(self, w: FinishWindow) -> None:
        job = self.job
        if job is None or w.activity != job.activity or w.agent != self.agent:
            return
        self._window_is(job, w.lo, w.hi)

    def _window_is(self, job: _Job, lo: float, hi: float) -> None:
        """The job's finish window is now [lo, hi]: a finish outside it is drawn again inside."""
        if job.activity not in self.hang and not (lo - 1e-9 <= job.finish <= hi + 1e-9):
            job.finish = self._draw(job.start, lo, hi, self._plan_now(job.epoch_ns))
            self.get_logger().info(f"goal {job.activity}: window now [{lo:.3f}, {hi:.3f}], will finish at {job.finish:.3f}")

    def _step(self) -> None:
        job = self.job
        if job is None:
            return
        now = self._plan_now(job.epoch_ns)
        if job.handle.is_cancel_requested or now >= job.finish:
            # the job ends here, and is recorded here: a repeat of its goal from now on gets this
            outcome = "canceled" if job.handle.is_cancel_requested else "finished"
            self.job, job.ended_at = None, now
            self.last = (job.key(), now, outcome)
            job.done.set_result(outcome)
        elif now >= job.next_feedback:
            job.next_feedback = now + 0.25
            fb = ExecuteActivity.Feedback()
            span = job.finish - job.start
            fb.progress = 0.0 if not math.isfinite(span) or span <= 0 else min(1.0, (now - job.start) / span)
            fb.expected_finish = job.finish if math.isfinite(job.finish) else 1e300
            job.handle.publish_feedback(fb)

    # the node-main protocol of ``spin_until``
    def begin(self) -> int:
        return 0

    def stop(self, why: str) -> None:
        if self.job is not None:
            self.job.done.set_result("canceled")

    def exit_code(self) -> int:
        return 0

    def should_exit(self) -> bool:
        return False


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args") :] if "--ros-args" in argv else []
    ap = argparse.ArgumentParser(prog="chaski robot", description="a robot behind the ExecuteActivity action")
    ap.add_argument("--fake", action="store_true", required=True, help="the fake robot (no physics); the only kind here")
    ap.add_argument("--agent", required=True)
    ap.add_argument("--namespace", default=topics.DEFAULT_NAMESPACE)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--slow", type=float, default=1.0, help="stretch every duration by this factor")
    ap.add_argument("--abort", action="append", default=[], metavar="ACTIVITY", help="abort this activity's goal")
    ap.add_argument("--hang", action="append", default=[], metavar="ACTIVITY", help="never answer this activity's goal")
    ap.add_argument("--use-sim-time", action="store_true")
    args = ap.parse_args(argv[: len(argv) - len(ros_args)])
    if args.slow <= 0:
        ap.error("--slow must be > 0")
    overrides = [Parameter("use_sim_time", value=True)] if args.use_sim_time else []
    rclpy.init(args=["chaski_robot", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    return spin_until(
        lambda: FakeRobot(args.agent, args.namespace.strip("/"), args.seed, args.slow, set(args.abort), set(args.hang), overrides)
    )


if __name__ == "__main__":
    sys.exit(main())
