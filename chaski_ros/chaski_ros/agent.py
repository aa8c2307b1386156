"""The agent node: one managed (lifecycle) rclpy node per agent, a thin adapter around the Dispatcher.

ROS time in, messages in (converted by ``convert``), publish what comes out, one timer set to
``wake_at`` (at the call's own time when the dispatcher left work, a slice per call: then at
once, on the wall clock, so the executor serves the messages and the robot between the slices). The ideas around it have rooms of their own: the join and the epoch rule (``join``),
the restart path (``rejoin``), the robot's action client (``robot_link``), the team's topics and
the relay of executions (``outbox``), status, drops and trace (``report``), the parameters
(``params``), the run's bound (``watchdog``), the growing table's builds on a thread of their
own (``growth``: with ``grow`` M > 0 on drawn candidates the node runs a ``GrowingDispatcher``)
and the node main (``spin``).

Lifecycle. configure loads the plan, loads its compiled form (given, or cached by plan hash, or
compiled now and cached) and checks its hash; activate joins the team and dispatches; deactivate
stops dispatching and cancels the robot's goal; cleanup drops the plan; shutdown is clean.
``autostart`` (default true) walks the node to active.

States: ``joining`` and ``ready`` until the epoch is fixed; then ``dispatching``, or
``recovering`` if the epoch is less than D away (a restart into a running team), which ends
``dispatching`` or ``observer`` (also the end of an agent the team declared lost); at the end ``done``, ``failed`` or ``stopped``.
Plan time is ``(ROS time - epoch)`` in seconds; with ``use_sim_time`` the ROS time is /clock's.
"""

from __future__ import annotations

import gc
import math
import sys
import time as _wall
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from chaski_core import protocol as p
from chaski_core.dispatch import CandidateTable, Dispatcher, Output, at_once
from chaski_core.dispatch.grow import GrowingDispatcher, Growth
from chaski_core.errors import ChaskiError
from chaski_core.plan import load_plan
from chaski_msgs_py.msg import AgentStatus

from . import params
from .cache import drawn_for, table_for
from .collector import CollectorClock
from .convert import PROTOCOL_VERSION, BadMessage, classify, from_ros, msg_ns
from .fresh_clock import FreshClock
from .growth import GrowthThread
from .join import Join, PeerWord
from .outbox import PeerTopics, Relay
from .rejoin import Observer, Rejoin, TeamEnd
from .report import Drops, Silences, status_msg, write_trace
from .robot_link import RobotLink
from .spin import spin_until
from .watchdog import Watchdog

__all__ = ["AgentNode", "main", "HELD"]

#: A spin of the executor longer than this (wall seconds) is logged and counted.
HELD = 0.25


class AgentNode(LifecycleNode):
    """One agent of a plan: its dispatcher over DDS, its robot behind the ExecuteActivity action."""

    def __init__(self, node_name: str, namespace: str, overrides: list[Parameter] | None = None) -> None:
        super().__init__(node_name, namespace=namespace, parameter_overrides=overrides or [])
        params.declare(self, node_name, namespace)
        self.agent = str(self.get_parameter("name").value)
        sim = bool(self.get_parameter("use_sim_time").value)
        self.fresh: FreshClock | None = FreshClock(node_name) if sim else None
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.finalized = False
        self._reset()

    def _reset(self) -> None:
        self.table: CandidateTable | None = None
        self.disp: Dispatcher | GrowingDispatcher | None = None
        self.growth: GrowthThread | None = None  # with ``grow``: the thread the table grows on
        self.state = "unconfigured"
        self.epoch_ns = 0
        self.team_end: TeamEnd | None = None
        self.activated_wall = 0.0
        self.last_error = ""
        self.drops = Drops(self.get_logger())
        self.relay = Relay()
        self.join: Join | None = None
        self.rejoin: Rejoin | None = None
        self.observer: Observer | None = None
        # every peer's execution heard, even those the dispatcher dropped (from an agent it
        # declared lost): the team's history, should the team turn out to have gone on without us
        self.heard_exec: dict[str, p.Execution] = {}
        self.topics: PeerTopics | None = None
        self.robot: RobotLink | None = None
        self.wake_timer: Any = None
        self.wake_at: float | None = None
        self.own_timers: list[Any] = []
        self.trace_written = False
        self.done_wall: float | None = None
        self.last_now = -math.inf
        self.wake_slack = 0.0
        self.late_wakes = 0
        self.call_stats: dict[str, float] = {
            "calls": 0,
            "slow": 0,
            "max_wall_s": 0.0,
            "max_cpu_s": 0.0,
            "gc_calls": 0,  # calls a pass of the garbage collector landed in
            "max_gc_s": 0.0,  # the most of one call that was the collector's
            "max_cpu_no_gc_s": 0.0,  # the largest call with no pass in it (CPU): the dispatcher's own bound
        }
        self.slowest_call: tuple[str, float] | None = None  # the largest call by CPU: its kind and plan time
        self.collector = CollectorClock()
        self.collector.install()
        self.slow_call = 0.05  # seconds of wall time: a call longer than this is logged
        self.spin_stats: dict[str, float] = {"spins": 0, "held": 0, "max_wall_s": 0.0}
        self.silences = Silences()
        self.clock_seen: tuple[int, float] = (0, 0.0)  # the last /clock value seen and the wall time it came

    def ros_now_ns(self) -> int:
        """ROS time now; with sim time the freshest /clock (see ``fresh_clock``), never behind the node's."""
        ns = self.get_clock().now().nanoseconds
        return max(ns, self.fresh.now_ns()) if self.fresh is not None else ns

    def plan_now(self) -> float:
        return (self.ros_now_ns() - self.epoch_ns) * 1e-9

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    # ------------------------------------------------------------------ lifecycle

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            plan_file = str(self._param("plan"))
            if not plan_file:
                raise ChaskiError("parameter 'plan' is empty: give the plan file")
            plan = load_plan(plan_file)
            if self.agent not in plan.agents:
                raise ChaskiError(f"agent {self.agent!r} is not one of the plan's agents {list(plan.agents)}")
            t0 = _wall.perf_counter()
            cache, candidates, grow = (
                Path(str(self._param("cache_dir"))),
                int(self._param("candidates")),
                int(self._param("grow")),
            )
            self.settle = float(self._param("settle"))
            lead = float(self._param("start_lead"))
            knobs: dict[str, Any] = {
                "settle": self.settle,
                "heartbeat": float(self._param("heartbeat")),
                "loss_timeout": float(self._param("loss_timeout")),
            }
            if grow < 0 or (grow and not candidates):
                raise ChaskiError(f"grow {grow}: give 0 (no growth) or M > 0 with candidates N > 0 (it tops up drawn candidates)")
            if grow and str(self._param("compiled")):
                raise ChaskiError("grow draws its candidates from the decision diagram: give no compiled file with it")
            if grow:
                growth = Growth(
                    grow, float(self._param("grow_lead")), int(self._param("grow_seed")), bool(self._param("grow_witnesses"))
                )
                self.table, comps, source = drawn_for(plan, cache, candidates)
                self.disp = GrowingDispatcher(comps, self.agent, growth, self.table, **knobs)
            else:
                self.table, source = table_for(plan, cache, str(self._param("compiled")) or None, candidates)
                self.disp = Dispatcher(self.table, self.agent, **knobs)
            # warm the table's caches (D-aware bounds per D, claim stacks) on a throwaway dispatcher
            # walked through the epoch, so the real one's first calls near the epoch are fast
            w0 = _wall.perf_counter()
            scratch = Dispatcher(self.table, self.agent, settle=self.settle, heartbeat=1.0, loss_timeout=1e9)
            at_once(scratch, scratch.start(-2 * self.settle), -2 * self.settle)  # each call's work to its end
            at_once(scratch, scratch.tick(-self.settle), -self.settle)
            # and this dispatcher's own work before the epoch, while the team has no epoch yet: so
            # its start, once the epoch is fixed, is one tick (a long start made the first wake-ups late)
            self.disp.prepare()
            if self.disp.failure is not None:
                raise ChaskiError(self.disp.failure)
            warm = _wall.perf_counter() - w0
            # what configure loaded lives as long as the node (two-arm: some 150,000 objects); a
            # full collection scanning it all would land inside a dispatcher call (about 50 ms)
            gc.collect()
            gc.freeze()
        except (ChaskiError, OSError) as exc:
            self.get_logger().error(f"configure failed: {exc}")
            self.last_error = str(exc)
            return TransitionCallbackReturn.FAILURE
        t = self.table
        grows = f", growing {grow} at a time, the switch {growth.lead:g} s after each growth point" if grow else ""
        self.get_logger().info(
            f"plan {plan.name!r} ({t.plan_hash[:19]}), compiled form from {source} in {_wall.perf_counter() - t0:.2f} s; "
            f"{t.K} candidates{grows}, {t.n} events; caches warmed in {warm:.2f} s"
        )
        if grow:
            self.growth = GrowthThread()
        self.agents = frozenset(t.agents)
        self.events = frozenset(t.events)
        self.watchdog = Watchdog.of(plan, self.settle, float(self._param("loss_timeout")))
        start_lead = lead if lead > 0 else max(1.0, 4 * self.settle)
        self.join = Join(self.agent, self.agents, start_lead, float(self._param("join_timeout")))
        self.rejoin = Rejoin(self.agent, self.settle)
        self.team_end = TeamEnd(self.agent, self.agents)
        self.topics = PeerTopics(self, t.n, self._on_peer, self._on_status)
        self.robot = RobotLink(
            self, self.agent, t.plan_hash, lambda: self.epoch_ns, self._dispatching, self._robot_done, self._robot_failed
        )
        self.state = "configured"
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.state != "configured":
            # a dispatcher runs one plan once: cleanup and configure again for a fresh run
            self.get_logger().error(f"cannot activate from {self.state!r}: clean up and configure again")
            return TransitionCallbackReturn.FAILURE
        self.state = "joining"
        self.activated_wall = _wall.monotonic()
        self.own_timers.append(self.create_timer(0.02, self._join_step))
        self.own_timers.append(self.create_timer(1.0, self._publish_status))
        if self.fresh is not None:  # on the wall clock: a sim-time timer stops with the /clock it would watch
            self.clock_seen = (0, _wall.monotonic())
            self.own_timers.append(self.create_timer(1.0, self._clock_check, clock=self.steady))
        self._publish_status()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_dispatching("deactivated")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        self._reset()
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self) -> None:
        if self.growth is not None:  # the node main's end: a job still running is waited for a little
            self.growth.close()
            self.growth = None
        self.collector.remove()
        super().destroy_node()

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_dispatching("shut down")
        self._teardown()
        self.finalized = True
        return TransitionCallbackReturn.SUCCESS

    def _teardown(self) -> None:
        for tm in self.own_timers:
            self.destroy_timer(tm)
        self._clear_wake()
        if self.growth is not None:
            self.growth.close()
            self.growth = None
        if self.topics is not None:
            self.topics.destroy()
        if self.robot is not None:
            self.robot.destroy()
        self.own_timers, self.topics, self.robot = [], None, None

    def _stop_dispatching(self, why: str) -> None:
        if self.robot is not None:
            self.robot.cancel()
        if self.state in ("dispatching", "observer", "joining", "ready", "recovering"):
            role = self.state
            self.state = "stopped"
            self.last_error = self.last_error or why
            self._write_trace(role)
            self._publish_status()

    def _dispatching(self) -> bool:
        return self.state == "dispatching" and self.disp is not None

    # ------------------------------------------------------------------ status

    def _publish_status(self) -> None:
        if self.topics is None:
            return
        d, o = self.disp, self.observer
        executed = 0
        if d is not None:
            executed = len(o.events) if self.state == "observer" and o is not None else len(d.history())
        self.topics.publish_status(
            status_msg(
                agent=self.agent,
                table=self.table,
                disp=d,
                state=self.state,
                ready_ns=self.join.ready_ns if self.join else 0,
                epoch_ns=self.epoch_ns,
                plan_time=self.plan_now() if self.epoch_ns else math.nan,
                executed=executed,
                counts=self.drops.counts,
                last_error=self.last_error,
            )
        )

    def _on_status(self, s: AgentStatus) -> None:
        if s.sender == self.agent or self.table is None or self.join is None:
            return
        if s.protocol_version != PROTOCOL_VERSION or s.plan_hash != self.table.plan_hash:
            self._drop("foreign_hash" if s.protocol_version == PROTOCOL_VERSION else "malformed", f"status from {s.sender!r}")
            return
        if s.sender not in self.agents:
            self._drop("unknown_sender", f"status from {s.sender!r}")
            return
        self.join.heard(s.sender, PeerWord(str(s.state), msg_ns(s.ready_stamp), msg_ns(s.epoch), int(s.events_executed)))
        if self.epoch_ns and self.done_wall is None and self.state in ("dispatching", "recovering"):
            why = self.join.epoch_conflict(self.epoch_ns)
            if why is not None:
                self._give_up(why)
                return
        if self.state == "observer":
            self._observer_maybe_done()

    def _drop(self, kind: str, detail: str) -> None:
        self.last_error = f"dropped {kind}: {detail}"
        if self.drops.drop(kind, detail):
            self._publish_status()

    # ------------------------------------------------------------------ joining and the restart path

    def _matched(self) -> bool:
        assert self.topics is not None and self.robot is not None
        return self.topics.matched(len(self.agents) - 1) and self.robot.server_ready()

    def _join_step(self) -> None:
        if self.robot is not None:
            self.robot.watchdog()
        if self.epoch_ns and self.done_wall is None and self.state in ("dispatching", "observer", "recovering"):
            self._watch()
        self._grow_step()  # a job that ended since the last call may have left another
        if self.state == "recovering":
            self._recover_step()
            return
        if self.state not in ("joining", "ready") or self.ros_now_ns() == 0 or self.join is None:
            return  # before the first /clock message ROS time is 0
        step = self.join.step(self.ros_now_ns(), self._matched, _wall.monotonic() - self.activated_wall)
        if step.ready:
            self.state = "ready"
            self._publish_status()
        if step.gave_up:
            self._give_up(step.gave_up)
            return
        if step.missing:
            self.last_error = f"join timeout: starting without {', '.join(step.missing)}"
            self.get_logger().warning(self.last_error)
        if step.epoch_ns is not None:
            self._fix_epoch(step.epoch_ns, step.why)

    def _fix_epoch(self, epoch_ns: int, why: str) -> None:
        assert self.disp is not None and self.rejoin is not None
        self.epoch_ns = epoch_ns
        self.wake_slack = self.settle / 2
        now = self._now()
        if now < -(self.settle + 1e-3):
            self.state = "dispatching"
            self.get_logger().info(f"epoch fixed ({why}) at ROS time {epoch_ns * 1e-9:.3f}; starting at plan time {now:.3f}")
            self._handle(self._call(self.disp.start, now), now)
            for msg in self.rejoin.take():
                if self.state == "dispatching":
                    self._feed(msg)
        else:
            self.state = "recovering"
            self.get_logger().info(
                f"joined a running team (epoch {why}, plan time now {now:.3f}): recovering the history from the peers' executions"
            )
        self._publish_status()

    def _recover_step(self) -> None:
        """A restart into a running team: resume dispatching unless declared lost or its robot was busy."""
        assert self.disp is not None and self.rejoin is not None and self.table is not None
        if self._team_over():
            # came up after the team's run: nothing is left to dispatch, its history is still kept
            # (transient-local) by the peers that stay up
            self._observe("the team's run is over (every peer done, failed or stopped, and the plan completed)")
            return
        step = self.rejoin.step(self.plan_now(), _wall.monotonic(), self._matched)
        if step.observe is not None:
            self._observe(step.observe)
            return
        if not step.resume:
            return
        if isinstance(self.disp, GrowingDispatcher):
            # the team may have switched tables since the epoch: which one is not in the history
            self._observe("a growing dispatcher cannot resume into a running team (which table it is on is not in the history)")
            return
        now = self._now()
        through = now - self.settle
        history, recent = self.rejoin.split(through)
        out = self._call(self.disp.resume, history, through, now, self.ros_now_ns(), recent)
        if self.state == "failed":
            return  # the dispatcher refused the recovered history: said and written by ``_give_up``
        if self.disp.failure is not None and not self.disp.history():
            # nothing was executed and the plan is already lost (its epoch's claim time went by
            # unclaimed): no peer can go on either, so the run fails here rather than observing
            self._give_up(self.disp.failure)
            return
        if self.disp.failure is not None:
            self._observe(f"cannot resume from the recovered history: {self.disp.failure}")
            return
        hist = self.disp.history()
        self.relay.known(set(hist))
        self.state = "dispatching"
        self.rejoin.resumed = True
        goal = self.disp.robot_goal()
        robot = "robot idle" if goal is None else f"re-attaching to its robot's goal {goal.activity} (started at {goal.time:.3f})"
        self.get_logger().info(
            f"resumed as a dispatcher at plan time {now:.3f}: {len(hist)} events recovered (through {through:.3f}), "
            f"not declared lost, {robot}"
        )
        if goal is not None and self.robot is not None:
            # the old incarnation's goal: the robot still runs it (or has just finished it), and a
            # goal sent again, the same activity, epoch and start, takes it over
            self.robot.command(goal)
        self._handle(out, now)
        self._publish_status()

    def _team_over(self) -> bool:
        if self.join is None or self.team_end is None:
            return False
        return self.team_end.over(self.join.peers, _wall.monotonic())

    def _observe(self, why: str, since: float | None = None) -> None:
        """Stay (or become) an observer of the running team, and say why (``since``: the plan time
        the team went on without this agent; what it executed from then on is not the team's)."""
        assert self.table is not None
        self.state = "observer"
        self.get_logger().warning(f"{why}: cannot dispatch, observing; the history is recovered from the peers' executions")
        self.last_error = f"observer: {why}"
        if self.robot is not None:
            self.robot.cancel()
        self._clear_wake()
        self.observer = Observer(self.table.n)
        held = self.rejoin.take() if self.rejoin is not None else []
        mine = self.disp.history() if self.disp is not None else {}
        if since is not None:  # a loss resolves before the executions of its instant
            mine = {e: v for e, v in mine.items() if v[0] < since - 1e-9}
            held = [*held, *self.heard_exec.values()]
        self.observer.take_in(mine, held)
        self._observer_maybe_done()
        self._publish_status()

    def _observer_maybe_done(self) -> None:
        o = self.observer
        if o is not None and self.join is not None and o.over(self.join.others()) and self.done_wall is None:
            self.get_logger().info(f"observer: history recovered, {len(o.events)} events")
            self._write_trace()
            self._publish_status()
            self.done_wall = _wall.monotonic()

    # ------------------------------------------------------------------ messages in

    def _on_peer(self, topic: str, ros: Any) -> None:
        if self.table is None or self.topics is None or self.rejoin is None:
            return
        try:
            msg = from_ros(ros)
        except BadMessage as exc:
            self._drop(exc.kind, f"on {topic}: {exc.detail}")
            return
        if msg.sender == self.agent:
            return  # our own publication echoed back
        kind = classify(msg, self.table.plan_hash, self.agents, self.events)
        if kind is not None:
            self._drop(kind, f"{type(msg).__name__} from {msg.sender!r} on {topic}")
            return
        if isinstance(msg, p.Claim):
            self.topics.heard_claim(msg)
        if isinstance(msg, p.Execution):
            self.heard_exec.setdefault(msg.event, msg)
        # plan time, as the heartbeat is sent and the loss timeout counts: a wall gap of one period
        # is no silence at rate 0.5 (before the epoch, ROS time stands in for plan time)
        gap, plan_gap = self.silences.heard(msg.sender, _wall.monotonic(), self.ros_now_ns() * 1e-9)
        if plan_gap > 2 * float(self._param("heartbeat")):
            self.get_logger().warning(
                f"heard {msg.sender} on {topic} after {plan_gap:.3f} s of plan time ({gap * 1e3:.0f} ms wall) of silence"
            )
        if isinstance(msg, p.LossClaim):
            self.get_logger().info(f"{msg.sender} claims {msg.lost} lost at {msg.time:.3f}")
        if self.state == "dispatching" and self.rejoin.resumed and isinstance(msg, p.LossClaim) and msg.lost == self.agent:
            # the peers drop what a lost agent says from now on: dispatching on would diverge
            self._observe(f"declared lost at {msg.time:.3f} (claimed by {msg.sender}) after resuming")
        elif self.state == "dispatching":
            self._feed(msg)
        elif self.state == "observer":
            if isinstance(msg, p.Execution) and self.observer is not None and self.observer.heard(msg):
                self.get_logger().info(f"observed {msg.event} at {msg.time:.3f} by {msg.agent}")
                self._observer_maybe_done()
        elif self.state in ("joining", "ready", "recovering"):
            self.rejoin.hold(msg, _wall.monotonic())

    def _robot_done(self, activity: str) -> None:
        assert self.disp is not None
        now = self._now()
        self.get_logger().info(f"robot: done {activity}, told at {now:.3f}")
        self._handle(self._call(self.disp.on_robot_done, activity, now), now)

    def _robot_failed(self, activity: str, why: str) -> None:
        self.last_error = f"robot failed {activity}: {why}"
        self.get_logger().error(f"{self.last_error}; the plan goes on only where a candidate allows it")
        self._publish_status()

    # ------------------------------------------------------------------ driving the dispatcher

    def _now(self) -> float:
        """Plan time now (never before what the dispatcher was last told), due wake-ups ticked first."""
        now = max(self.last_now, self.plan_now())
        self._catch_up(now)
        self.last_now = max(self.last_now, now)
        return self.last_now

    def _feed(self, msg: p.Message) -> None:
        assert self.disp is not None
        now = self._now()
        self._handle(self._call(self.disp.on_message, msg, now), now)

    def _call(self, fn: Callable[..., Output], *args: Any) -> Output:
        """One dispatcher call, timed (wall: sim time stands still while the executor is busy)."""
        stats, swept = self.call_stats, self.collector.total_s
        w0, c0 = _wall.perf_counter(), _wall.thread_time()
        try:
            out = fn(*args)
        except ChaskiError as exc:  # the dispatcher cannot go on (a grown table that could not be built)
            self._give_up(str(exc))
            return Output()
        wall, cpu = _wall.perf_counter() - w0, _wall.thread_time() - c0
        swept = self.collector.total_s - swept
        stats["calls"] += 1
        stats["max_wall_s"] = max(stats["max_wall_s"], wall)
        if cpu > stats["max_cpu_s"]:
            stats["max_cpu_s"] = cpu
            at = args[-1] if isinstance(args[-1], (int, float)) else self.last_now  # resume ends in the messages heard
            self.slowest_call = (fn.__name__, float(at))
        if swept > 0:
            stats["gc_calls"] += 1
            stats["max_gc_s"] = max(stats["max_gc_s"], swept)
        else:
            stats["max_cpu_no_gc_s"] = max(stats["max_cpu_no_gc_s"], cpu)
        if wall > self.slow_call:
            stats["slow"] += 1
            # CPU beside wall tells the dispatcher's own work from time the process was not run,
            # and the collector's share from the dispatcher's
            self.get_logger().warning(
                f"a dispatcher call ({fn.__name__}) took {wall * 1e3:.0f} ms wall, {cpu * 1e3:.0f} ms CPU"
                f" ({swept * 1e3:.0f} ms of it the garbage collector)"
            )
        return out

    def _handle(self, out: Output, now: float) -> None:
        """Publish what the dispatcher said, command the robot, relay new executions, set the wake-up."""
        d, t, topics, robot = self.disp, self.table, self.topics, self.robot
        assert d is not None and t is not None and topics is not None and robot is not None
        for msg in out.messages:
            self.relay.sent(msg)
            topics.publish(msg)
            if isinstance(msg, p.LossClaim):
                since = d.last_heard.get(msg.lost, math.nan)
                self.get_logger().warning(f"claiming {msg.lost} lost at {msg.time:.3f}: silent since plan time {since:.3f}")
        hist = d.history()
        new = self.relay.new(hist)
        for tm, e in new:
            self.get_logger().info(f"executed {e} at {tm:.3f} by {hist[e][1]}")
            if self.relay.first(e):
                topics.publish(p.Execution(self.agent, t.plan_hash, e, tm, hist[e][1]))
        for cmd in out.commands:
            robot.command(cmd)
        if new:
            self._publish_status()
        if d.declared_lost is not None:
            # the team goes on without this agent (crossing loss claims: the first stood), so it
            # follows the rest of the run as a restarted agent declared lost does
            by, when = d.declared_lost
            self._observe(f"declared lost by {by} at {when:.3f} (silent for longer than the loss timeout)", since=when)
            return
        if d.finished:
            self._over()
            return
        self._set_wake(out.wake_at, now)
        self._grow_step()

    def _grow_step(self) -> None:
        """Hand the growing dispatcher's next job, if any, to its thread (between calls)."""
        if self.growth is not None and isinstance(self.disp, GrowingDispatcher) and self.state == "dispatching":
            self.growth.step(self.disp)

    def _clear_wake(self) -> None:
        if self.wake_timer is not None:
            self.destroy_timer(self.wake_timer)
            self.wake_timer = None

    def _set_wake(self, wake_at: float | None, now: float) -> None:
        """The one timer, set to the dispatcher's ``wake_at`` (plan time).

        Its period counts from the plan time at which it is made, not from ``now`` (the time the
        call that asked for it was given): the call took wall time, and a period counted from
        before it made every wake-up late by the call's length. A 106 ms ``start`` made the epoch's
        claim wake-up 106 ms late, more than D/2 at D = 200 ms, and the epoch was never claimed.

        A wake-up already due (the dispatcher left work: ``wake_at`` is the call's own time) goes
        on the wall clock, to run at the executor's next turn, after what is waiting for it. On sim
        time a timer fires only once the node's own clock has taken a later /clock message: each
        slice then waited 0.1 s of plan time at rate 2, and the ten slices that followed a robot's
        finish put its end's claim a second late (the six-ball launch test, 2026-12-24).
        """
        if wake_at == self.wake_at and self.wake_timer is not None:
            return
        self._clear_wake()
        self.wake_at = wake_at
        if wake_at is None:
            return
        delay = wake_at - max(now, self.plan_now())
        if delay <= 0:
            self.wake_timer = self.create_timer(1e-4, self._on_wake, clock=self.steady)
        else:
            self.wake_timer = self.create_timer(delay, self._on_wake)

    def _on_wake(self) -> None:
        if self.state != "dispatching" or self.disp is None or self.wake_at is None:
            self._clear_wake()  # nothing to wake for: a wall-clock timer would fire again at once
            return
        now = self.plan_now()
        if now < self.wake_at - 1e-4:  # a sim-time timer can fire early: wait the rest
            target, self.wake_at = self.wake_at, None
            self._set_wake(target, now)
            return
        self._catch_up(now)

    def _catch_up(self, now: float) -> None:
        """Tick a due wake-up before anything else happens at ``now``.

        A wake-up a clock step late still ticks at the time it asked for (the dispatcher claims
        an event D ahead of its time); the lateness eats into D, which must cover it plus the
        delivery. Later than ``wake_slack``, it ticks at ``now``. (The epoch's claim is made in
        ``start``, long before 0, so no late wake-up can lose it.)
        """
        target = self.wake_at
        if target is None or target > now or self.disp is None:
            return
        self._clear_wake()
        self.wake_at = None
        at = max(target, self.last_now) if now - target < self.wake_slack else now
        if now - target >= self.wake_slack:
            self.late_wakes += 1
            self.get_logger().warning(
                f"a wake-up for plan time {target:.3f} came {now - target:.3f} s late: ticking at {now:.3f}"
            )
        self.last_now = max(self.last_now, at)
        self._handle(self._call(self.disp.tick, at), at)

    # ------------------------------------------------------------------ the end

    def _watch(self) -> None:
        """The run's bound (``watchdog``): past it, fail with the reason instead of waiting on."""
        assert self.table is not None and self.disp is not None
        o = self.observer
        executed = o.events if self.state == "observer" and o is not None else self.disp.history()
        if self.state != "dispatching" and self._team_over():
            # the plan's horizon bounds a run still going; a finished team's history only has to
            # arrive, which it does within the join's allowance of wall time or not at all
            limit = float(self._param("join_timeout"))
            assert self.team_end is not None
            if self.team_end.overdue(_wall.monotonic(), limit):
                left = self.table.n - len(executed)
                self._give_up(
                    f"the team's run is over and its history was not whole {limit:g} s (wall) after that was seen: "
                    f"{left} of {self.table.n} events not heard"
                )
            return
        why = self.watchdog.check(self.plan_now(), executed, self.table.n, self.state == "dispatching")
        if why is not None:
            self._give_up(why)

    def _clock_check(self) -> None:
        """With sim time, on the wall clock: a /clock silent for the join timeout (wall) ends the run,
        which would otherwise wait forever in a plan time that does not pass."""
        if self.done_wall is not None or self.state in ("done", "failed", "stopped", "unconfigured", "configured"):
            return
        ns, since = self.clock_seen
        now_ns, wall = self.ros_now_ns(), _wall.monotonic()
        if now_ns != ns:
            self.clock_seen = (now_ns, wall)
            return
        limit = float(self._param("join_timeout"))
        if wall - since > limit:
            heard = f"sim time stuck at {now_ns * 1e-9:.3f}" if now_ns else "none heard yet"
            self._give_up(f"no /clock for {wall - since:.0f} s wall ({heard}; the limit is the join timeout, {limit:g} s)")

    def _give_up(self, why: str) -> None:
        """Fail the run with ``why``: the robot's goal cancelled, the trace written, the status said."""
        self.last_error = why
        self.get_logger().error(f"plan failed: {why}")
        role, self.state = self.state, "failed"
        self._clear_wake()
        if self.robot is not None:
            self.robot.cancel()
        self._write_trace(role)
        self._publish_status()
        self.done_wall = _wall.monotonic()

    def _over(self) -> None:
        d, robot = self.disp, self.robot
        assert d is not None and robot is not None
        if self.done_wall is not None:
            return
        self._clear_wake()
        if d.done:
            self.state = "done"
            self.get_logger().info(f"plan completed: {len(d.history())} events")
        else:
            self.state = "failed"
            robot.note_overdue(self.last_now)
            notes = robot.summary()
            self.last_error = f"{d.failure or 'unknown'}" + (f" ({notes})" if notes else "")
            self.get_logger().error(f"plan failed: {self.last_error}")
            robot.cancel()
        self._write_trace()
        self._publish_status()
        self.done_wall = _wall.monotonic()

    def _write_trace(self, role: str | None = None) -> None:
        path = str(self._param("trace"))
        if not path or self.trace_written or self.table is None or self.disp is None:
            return
        self.trace_written = True
        d, t = self.disp, self.table
        observer = (role or self.state) == "observer"
        hist = self.observer.events if observer and self.observer is not None else d.history()
        robot = self.robot
        write_trace(
            path,
            t,
            hist,
            agent=self.agent,
            observer=observer,
            completed=self.state == "done" or (observer and len(hist) == t.n),
            reason=None if self.state == "done" else self.last_error,
            epoch_ns=self.epoch_ns,
            stats=vars(d.stats).copy(),
            dropped=dict(self.drops.counts),
            robot=dict(robot.notes) if robot else {},
            claim_wall=self.topics.claim_wall if self.topics else {"sent": {}, "received": {}},
            calls={
                **self.call_stats,
                "slowest": None if self.slowest_call is None else {"call": self.slowest_call[0], "at": self.slowest_call[1]},
                "gc_passes": self.collector.passes,  # in the whole process, in calls or not
                "late_wakes": self.late_wakes,
                "result_retries": robot.retries if robot else 0,
            },
            spins=dict(self.spin_stats),
            publish=dict(self.topics.publish_stats) if self.topics else {},
            silences=dict(self.silences.longest),
            **({"growth": self.growth.summary(d)} if self.growth is not None and isinstance(d, GrowingDispatcher) else {}),
        )

    # ------------------------------------------------------------------ the node main's protocol (``spin``)

    def begin(self) -> int:
        """Walk to active if ``autostart``; 0, or 2 if the plan could not be configured."""
        if bool(self._param("autostart")):
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                return 2
            self.trigger_activate()
        return 0

    def stop(self, why: str) -> None:
        self._stop_dispatching(why)

    def spun(self, wall: float) -> None:
        """One spin of the executor took ``wall`` seconds: a long one held every callback behind it."""
        self.spin_stats["spins"] += 1
        self.spin_stats["max_wall_s"] = max(self.spin_stats["max_wall_s"], wall)
        if wall > HELD:
            self.spin_stats["held"] += 1
            self.get_logger().warning(f"the executor was held {wall * 1e3:.0f} ms wall by one spin")

    def exit_code(self) -> int:
        return 0 if self.state in ("done", "observer") else 1

    def should_exit(self) -> bool:
        return self.finalized or (
            self.done_wall is not None
            and bool(self._param("exit_when_done"))
            and _wall.monotonic() - self.done_wall > 1.0  # linger: let the last messages go out
        )


def main(argv: list[str] | None = None) -> int:
    """``chaski agent`` / ``ros2 run chaski_ros agent``: the Jazzy node main."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args") :] if "--ros-args" in argv else []
    args = params.parser().parse_args(argv[: len(argv) - len(ros_args)])
    rclpy.init(args=["chaski_agent", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    return spin_until(lambda: AgentNode(args.name or "agent", args.namespace.strip("/"), params.overrides(args)))


if __name__ == "__main__":
    sys.exit(main())
