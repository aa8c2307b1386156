"""``chaski sim``: the rclpy simulator node that serves every arm's robot action with PyBullet.

The node (named ``sim``, in the team's namespace) owns the simulated time: it steps the physics
at 240 Hz, ``--rate`` times faster than real time, and publishes ``/clock`` from it, so every
agent runs on sim time. For each agent A of the plan it serves the ``A/execute_activity`` action
(ExecuteActivity: the goal's activity becomes that arm's motion, timed to end inside the goal's
finish window) and follows window updates on ``A/finish_window``; it publishes both arms on
``/joint_states``. A goal sent again (a restarted agent re-attaching, ``chaski_ros.reattach``)
takes the arm's running motion over, or gets the outcome of the motion it repeats if that one has
ended. When every agent has reported done, failed or stopped (or on SIGINT/SIGTERM)
it checks the world, publishes the result on ``sim/world_check`` and logs it, writes its
pictures, and exits 0 only if the world check passed.

    chaski sim --plan PLAN [--rate R] [--slow ARM=FACTOR] [--out DIR] [--namespace NS]
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import signal
import sys
import threading
import time as wall
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from chaski_core.compile import plan_hash
from chaski_core.errors import ChaskiError, PlanError
from chaski_core.plan import Plan, load_plan
from chaski_ros.pace import SimClock
from chaski_ros.reattach import SUPERSEDED, GoalKey, same_goal

from .render import Camera, save_gif, snapshot
from .workcell import Outcome, Workcell
from .world import DT

__all__ = ["main", "parse_slow", "SimNode"]

PROTOCOL_VERSION = 1
CLOCK_OFFSET = 1000.0  # ROS time of world time 0: ROS time 0 means "no clock yet" to rclpy
CLOCK_HZ = 100.0  # /clock messages per wall second (each agent handles every one: keep it modest)
JOINTS_HZ = 20.0  # /joint_states messages per wall second
FEEDBACK_EVERY = 60  # physics steps per action feedback (4 Hz of sim time)
DONE_STATES = {"done", "failed", "stopped"}


def parse_slow(items: Sequence[str]) -> dict[str, float]:
    """``ARM=FACTOR`` pairs from the command line."""
    out: dict[str, float] = {}
    for item in items:
        arm, sep, value = item.partition("=")
        try:
            factor = float(value)
        except ValueError:
            factor = math.nan
        if not sep or not arm or not math.isfinite(factor) or factor <= 0:
            raise ChaskiError(f"--slow {item!r}: need ARM=FACTOR with a positive number, e.g. --slow left=1.5")
        out[arm] = factor
    return out


@dataclass
class _Goal:
    """An accepted goal being executed: its handle, its epoch and the future its coroutine awaits."""

    agent: str
    activity: str
    handle: Any
    epoch: float  # ROS time (s) of plan time 0
    future: Any
    key: GoalKey
    outcome: Outcome | None = None
    canceled: bool = False
    extra: dict[str, Any] = field(default_factory=dict)


def _key(goal: Any) -> GoalKey:
    """What identifies an ExecuteActivity goal (``chaski_ros.reattach``)."""
    return (str(goal.activity), int(goal.epoch.sec) * 1_000_000_000 + int(goal.epoch.nanosec), float(goal.start_time))


class SimNode:
    """The node and its main loop (not an rclpy Node subclass).

    The physics runs in the main thread, paced to the rate; the executor spins in a thread of
    its own (a spin here costs milliseconds, far too much to do between 240 Hz physics steps).
    Both touch the workcell and the goals only under ``self.lock``."""

    def __init__(
        self, plan: Plan, rate: float, slow: dict[str, float], out: Path | None, namespace: str, gif_every: float
    ) -> None:
        import rclpy
        from rclpy.action import ActionServer, CancelResponse, GoalResponse
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String

        from chaski_msgs_py.action import ExecuteActivity
        from chaski_msgs_py.msg import AgentStatus, FinishWindow
        from chaski_ros import qos, topics

        self.rclpy = rclpy
        self.plan, self.rate, self.out = plan, rate, out
        self.hash = plan_hash(plan)
        self.workcell = Workcell(plan, slow)
        self.node = Node("sim", namespace=namespace)
        self.log = self.node.get_logger()
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._Result, self._Feedback = ExecuteActivity.Result, ExecuteActivity.Feedback
        self._Clock, self._JointState, self._String = Clock, JointState, String
        self.clock_pub = self.node.create_publisher(Clock, topics.CLOCK, qos.clock())
        self.joints_pub = self.node.create_publisher(JointState, "/joint_states", 10)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.check_pub = self.node.create_publisher(String, "sim/world_check", latched)
        self.goals: dict[str, _Goal] = {}
        self.ended: dict[str, tuple[GoalKey, Outcome]] = {}  # per agent, the last motion ended and how
        self.agent_state: dict[str, str] = {}
        self.servers = []
        for agent in plan.agents:
            self.servers.append(
                ActionServer(
                    self.node,
                    ExecuteActivity,
                    topics.execute_activity(agent),
                    execute_callback=self._execute,
                    goal_callback=lambda goal, a=agent: self._accept(a, goal, GoalResponse),
                    cancel_callback=lambda _req: CancelResponse.ACCEPT,
                )
            )
            self.node.create_subscription(
                FinishWindow, topics.finish_window(agent), functools.partial(self._window, agent), qos.finish_window()
            )
        # deeper than the agents' depth-1 status profile: one history is shared by all writers of a
        # topic, so two agents' words arriving together would otherwise leave only the last
        status_qos = qos.status()
        status_qos.depth = 32
        self.node.create_subscription(AgentStatus, topics.STATUS, self._status, status_qos)
        self.stop_reason: str | None = None
        self.camera = Camera(400, 300)
        self.states: list[tuple[float, Any]] = []  # (sim time, world state) for the GIF, drawn after the run
        self.gif_every = max(1, round(gif_every / DT)) if gif_every > 0 else 0
        self.clock_every = max(1, round(rate / (CLOCK_HZ * DT)))
        self.joints_every = max(1, round(rate / (JOINTS_HZ * DT)))
        self.started_motion = False
        self.plan_base: float | None = None  # world time of plan time 0, from the first goal
        self.outcomes: list[Outcome] = []
        self.lock = threading.RLock()
        self._spinning = True
        self._ros_thread = threading.Thread(target=self._spin_ros, name="ros", daemon=True)

    def _spin_ros(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            while self._spinning and self.rclpy.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:
            pass

    # -- time -----------------------------------------------------------------------------------

    def ros_now(self) -> float:
        return CLOCK_OFFSET + self.workcell.time

    def _stamp(self, t: float) -> Any:
        from builtin_interfaces.msg import Time

        sec = math.floor(t)
        return Time(sec=int(sec), nanosec=min(999_999_999, round((t - sec) * 1e9)))

    # -- ROS callbacks --------------------------------------------------------------------------

    def _accept(self, agent: str, goal: Any, response: Any) -> Any:
        with self.lock:
            return self._accept_locked(agent, goal, response)

    def _accept_locked(self, agent: str, goal: Any, response: Any) -> Any:
        why = None
        if goal.protocol_version != PROTOCOL_VERSION:
            why = f"protocol version {goal.protocol_version}, this simulator speaks {PROTOCOL_VERSION}"
        elif goal.plan_hash != self.hash:
            why = f"plan hash {goal.plan_hash[:12]} is not this simulator's {self.hash[:12]} ({self.plan.source})"
        elif goal.agent != agent:
            why = f"goal for agent {goal.agent!r} sent to the action of {agent!r}"
        elif agent in self.goals and not same_goal(self.goals[agent].key, _key(goal)):
            why = f"{agent} is busy with {self.goals[agent].activity}"
        else:
            try:
                act = self.plan.activity(goal.activity)
                if agent not in act.options:
                    why = f"{agent} has no option for {goal.activity}"
            except KeyError:
                why = f"the plan has no activity {goal.activity!r}"
        if why is not None:
            self.log.error(f"rejected goal {goal.activity!r} of {agent}: {why}")
            return response.REJECT
        return response.ACCEPT

    async def _execute(self, handle: Any) -> Any:
        from rclpy.task import Future

        g = handle.request
        epoch = g.epoch.sec + g.epoch.nanosec * 1e-9
        base = epoch - CLOCK_OFFSET  # world time of plan time 0
        result = self._Result()
        key = _key(g)
        with self.lock:
            running = self.goals.get(g.agent)
            ended = self.ended.get(g.agent)
        if running is not None and same_goal(running.key, key):
            return await self._reattach(running, handle, base, result)
        if ended is not None and same_goal(ended[0], key):
            out = ended[1]
            self.log.info(f"{g.agent}: {g.activity} sent again after it ended at plan time {out.finish - base:.3f}")
            return self._answer(handle, out, base, result)
        with self.lock:
            try:
                self.workcell.start(g.agent, g.activity, base + g.finish_lo, base + g.finish_hi, base + g.start_time)
            except ChaskiError as exc:
                self.log.error(f"{g.agent} cannot start {g.activity}: {exc}")
                result.success, result.message = False, str(exc)
                result.finish_time = self.workcell.time - base
                handle.abort()
                return result
            self.started_motion = True
            if self.plan_base is None:
                self.plan_base = base
                self.workcell.plan_base = base
            goal = _Goal(g.agent, g.activity, handle, epoch, Future(executor=self.executor), key)
            self.goals[g.agent] = goal
            self.log.info(
                f"{g.agent} starts {g.activity} at plan time {self.workcell.time - base:.3f}, "
                f"window [{g.finish_lo:.3f}, {g.finish_hi:.3f}] ({self.plan.motions[g.activity].kind})"
            )
        await goal.future
        with self.lock:
            if self.goals.get(g.agent) is goal:
                self.goals.pop(g.agent)
            if goal.outcome is not None:
                self.ended[g.agent] = (key, goal.outcome)
        if goal.handle is not handle:
            return self._superseded(handle, base, result)
        return self._answer(handle, goal.outcome, base, result, goal.canceled)

    async def _reattach(self, goal: _Goal, handle: Any, base: float, result: Any) -> Any:
        """The running motion's goal sent again: the new goal takes it over; the old one is told so."""
        g = handle.request
        with self.lock:
            goal.handle = handle
            # the repeat carries the window last promised (an update the old agent sent may be lost)
            self.workcell.update_window(goal.agent, goal.activity, base + g.finish_lo, base + g.finish_hi)
        self.log.info(f"{goal.agent}: {goal.activity} sent again: re-attached to the running motion")
        await goal.future
        if goal.handle is not handle:
            return self._superseded(handle, base, result)
        return self._answer(handle, goal.outcome, base, result, goal.canceled)

    def _superseded(self, handle: Any, base: float, result: Any) -> Any:
        result.success, result.message = False, SUPERSEDED
        result.finish_time = self.workcell.time - base
        handle.abort()
        return result

    def _answer(self, handle: Any, out: Outcome | None, base: float, result: Any, canceled: bool = False) -> Any:
        """The goal's result from its motion's outcome (or its cancellation)."""
        if canceled:
            result.success, result.message = False, "canceled"
            result.finish_time = self.workcell.time - base
            if handle.is_cancel_requested:
                handle.canceled()
            else:  # a repeat that came in as its motion was being cancelled: it never asked to
                handle.abort()
            return result
        assert out is not None
        g = handle.request
        result.success, result.message, result.finish_time = out.success, out.message, out.finish - base
        if out.success:
            handle.succeed()
        else:
            handle.abort()
        line = f"{g.agent} finished {g.activity} at plan time {out.finish - base:.3f}: {out.message}"
        if out.success:
            self.log.info(line)
        else:
            self.log.error(line)
        return result

    def _window(self, agent: str, msg: Any) -> None:
        with self.lock:
            self._window_locked(agent, msg)

    def _window_locked(self, agent: str, msg: Any) -> None:
        goal = self.goals.get(agent)
        if msg.plan_hash != self.hash or goal is None or msg.activity != goal.activity:
            return  # an update for another plan or for a goal that has already ended
        base = goal.epoch - CLOCK_OFFSET
        if self.workcell.update_window(agent, msg.activity, base + msg.lo, base + msg.hi):
            self.log.info(f"{agent}: window of {msg.activity} now [{msg.lo:.3f}, {msg.hi:.3f}]")

    def _status(self, msg: Any) -> None:
        if msg.plan_hash == self.hash and msg.sender in self.plan.agents:
            with self.lock:
                self.agent_state[msg.sender] = msg.state

    # -- the loop -------------------------------------------------------------------------------

    def _publish(self) -> None:
        steps = self.workcell.world.steps
        now = self.ros_now()
        if steps % self.clock_every == 0:
            msg = self._Clock()
            msg.clock = self._stamp(now)
            self.clock_pub.publish(msg)
        if steps % self.joints_every == 0:
            js = self._JointState()
            js.header.stamp = self._stamp(now)
            w = self.workcell.world
            for arm in self.plan.agents:
                js.name.extend(w.joint_names(arm))
                js.position.extend(w.joint_positions(arm))
            self.joints_pub.publish(js)
        if steps % FEEDBACK_EVERY == 0:
            for agent, goal in self.goals.items():
                entry = self.workcell.runs.get(agent)
                if entry is None:
                    continue
                fb = self._Feedback()
                fb.progress = float(entry[1].progress)
                fb.expected_finish = float(entry[1].expected_finish(self.workcell.time) - (goal.epoch - CLOCK_OFFSET))
                goal.handle.publish_feedback(fb)

    def run(self, limit: float | None) -> dict[str, Any]:
        w = self.workcell.world
        if self.out is not None:
            snapshot(w, caption="start").save(self.out / "scene_start.png")
        self.log.info(
            f"simulating {self.plan.name!r} ({', '.join(self.plan.agents)}) at {self.rate:g}x real time; "
            f"slow: {', '.join(f'{a} x{f:g}' for a, f in self.workcell.slow.items() if f != 1) or 'none'}"
        )
        for line in self.workcell.out_of_reach():
            self.log.warning(f"--slow: {line}")
        self._ros_thread.start()
        t_wall0 = wall.monotonic()
        # the physics steps only up to this clock's time: a stalled loop pauses sim time, it does
        # not race ahead afterwards (``chaski_ros.pace``, the clock process's rule)
        pace = SimClock(self.rate, w.time, max_step=max(0.05, 5 * DT / self.rate), wall=t_wall0)
        grace_until: float | None = None
        while self.stop_reason is None:
            woke = False
            with self.lock:
                for agent, goal in list(self.goals.items()):
                    if goal.handle.is_cancel_requested and not goal.future.done():
                        self.workcell.cancel(agent)
                        goal.canceled = True
                        goal.future.set_result(None)
                        woke = True
                for out in self.workcell.step():
                    self.outcomes.append(out)
                    done = self.goals.get(out.agent)
                    if done is not None and done.activity == out.activity and not done.future.done():
                        done.outcome = out
                        done.future.set_result(None)
                        woke = True
                self._publish()
            if woke:
                self.executor.wake()  # the goal's coroutine resumes in the executor thread
            if self.gif_every and self.started_motion and w.steps % self.gif_every == 0:
                self.states.append((w.time, w.capture()))  # rendering here would hold the GIL for ~50 ms
            if (
                self.agent_state
                and set(self.plan.agents) <= set(self.agent_state)
                and all(s in DONE_STATES for s in self.agent_state.values())
            ):
                # every agent is over; keep the clock going a moment so they can write their traces
                grace_until = grace_until if grace_until is not None else wall.monotonic() + 1.0
                if wall.monotonic() >= grace_until:
                    self.stop_reason = (
                        "every agent is done (" + ", ".join(f"{a} {s}" for a, s in sorted(self.agent_state.items())) + ")"
                    )
            if limit is not None and w.time >= limit:
                self.stop_reason = f"the time limit of {limit:g} s of sim time passed"
            before = pace.paused
            pace.advance(wall.monotonic())
            if pace.paused > before + 0.1:
                self.log.warning(
                    f"the physics loop was held {pace.paused - before:.3f} s: sim time paused, not jumped "
                    f"(paused {pace.paused:.3f} s in all)"
                )
            ahead = pace.wait(w.time)
            if ahead > 0:
                wall.sleep(ahead)
        elapsed = wall.monotonic() - t_wall0
        return self.finish(elapsed)

    def finish(self, elapsed: float) -> dict[str, Any]:
        w = self.workcell.world
        with self.lock:
            for agent in list(self.workcell.runs):
                activity = self.workcell.cancel(agent)
                goal = self.goals.get(agent)
                if goal is not None and not goal.future.done():  # its client hears why it ends
                    goal.outcome = Outcome(agent, str(activity), w.time, False, f"the simulator stopped: {self.stop_reason}")
                    goal.future.set_result(None)
            check = self.workcell.world_check()
        self.executor.wake()
        report = {
            "ok": bool(check["ok"]),
            "details": check,
            "stopped": self.stop_reason,
            "sim_time": w.time,
            "wall_time": elapsed,
            "rate_achieved": w.time / elapsed if elapsed > 0 else None,
        }
        msg = self._String()
        msg.data = json.dumps(report)
        self.check_pub.publish(msg)
        verdict = "passed" if check["ok"] else "FAILED: " + "; ".join(check["problems"])  # type: ignore[arg-type]
        (self.log.info if check["ok"] else self.log.error)(
            f"world check {verdict} (stopped: {self.stop_reason}; {w.time:.1f} s of sim time in {elapsed:.1f} s, "
            f"{report['rate_achieved'] or 0:.1f}x real time)"
        )
        if self.out is not None:
            snapshot(w, caption="end: " + ("world check passed" if check["ok"] else "world check FAILED")).save(
                self.out / "scene_end.png"
            )
            if self.states:
                self._write_gif()
            (self.out / "world_check.json").write_text(json.dumps(report, indent=1))
        wall.sleep(0.3)  # the executor thread keeps serving: the latched world check reaches late subscribers
        return report

    def _write_gif(self) -> None:
        """Draw the recorded states (at most 150 frames) and write scene.gif; the world is left as drawn."""
        assert self.out is not None
        w = self.workcell.world
        t0 = self.plan_base if self.plan_base is not None else self.states[0][0]
        frames = []
        for t, state in self.states[:: max(1, len(self.states) // 150)]:
            w.restore(state)
            frames.append(snapshot(w, self.camera, caption=f"plan time {t - t0:5.1f} s", labels=False))
        save_gif(frames, self.out / "scene.gif")

    def close(self) -> None:
        self._spinning = False
        if self._ros_thread.is_alive():
            self._ros_thread.join(timeout=5)
        for server in self.servers:
            server.destroy()
        self.node.destroy_node()
        self.workcell.close()


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="chaski sim", description="PyBullet simulator of the two-arm workcell behind the robot action"
    )
    p.add_argument("--plan", required=True, help="the chaski-plan/1 file (needs a motions section)")
    p.add_argument("--rate", type=float, default=1.0, help="sim time per wall time (default 1: real time)")
    p.add_argument("--slow", action="append", default=[], metavar="ARM=FACTOR", help="make an arm's motions FACTOR times slower")
    p.add_argument("--out", metavar="DIR", help="write scene_start.png, scene_end.png, scene.gif, world_check.json here")
    p.add_argument("--namespace", default="chaski", help="the team's namespace (default chaski)")
    p.add_argument("--gif-every", type=float, default=0.5, help="sim seconds between GIF frames (0: no GIF; default 0.5)")
    p.add_argument("--limit", type=float, default=None, help="stop after this many seconds of sim time")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``chaski sim`` and of ``ros2 run chaski_sim sim``."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        if not (math.isfinite(args.rate) and args.rate > 0):
            raise ChaskiError("--rate must be a positive number")
        plan = load_plan(args.plan)
        slow = parse_slow(args.slow)
        out = Path(args.out) if args.out else None
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
        import rclpy
        from rclpy.signals import SignalHandlerOptions

        rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
        sim = SimNode(plan, args.rate, slow, out, args.namespace, args.gif_every)
    except PlanError as exc:
        print(f"chaski sim: malformed plan\n{exc}", file=sys.stderr)
        _shutdown()
        return 2
    except ChaskiError as exc:
        print(f"chaski sim: {exc}", file=sys.stderr)
        _shutdown()
        return 2

    def stop(signum: int, _frame: object) -> None:
        sim.stop_reason = f"signal {signal.Signals(signum).name}"

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    try:
        report = sim.run(args.limit)
    finally:
        sim.close()
        _shutdown()
    return 0 if report["ok"] else 1


def _shutdown() -> None:
    try:
        import rclpy

        rclpy.try_shutdown()
    except ImportError:
        pass


if __name__ == "__main__":
    sys.exit(main())
