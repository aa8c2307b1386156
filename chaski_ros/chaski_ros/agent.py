"""The agent node: one managed (lifecycle) rclpy node per agent, a thin adapter around the Dispatcher.

ROS time in, messages in, publish what comes out, one timer set to ``wake_at``; the robot behind
the ``ExecuteActivity`` action of the agent's namespace.

Lifecycle. configure loads the plan, loads its compiled form (given, or cached by plan hash, or
compiled now and cached) and checks its hash; activate joins the team and dispatches; deactivate
stops dispatching and cancels the robot's goal; cleanup drops the plan; shutdown is clean.
``autostart`` (default true) walks the node to active.

Joining and the epoch rule (every agent computes the same epoch from the same messages).
An active agent publishes ``AgentStatus`` (transient-local) in state ``joining``. Once it has heard
a status with the same plan hash from every agent of the plan, every peer topic is matched by
every peer, and its robot's action server is up, it stamps ``ready_stamp`` with its ROS time and
publishes state ``ready``. When it holds the ready stamps of every agent, the epoch (plan time 0)
is ``max(ready stamps) + start_lead``; ``start_lead`` (default max(1 s, 4 D)) leaves every agent
time to start its dispatcher more than D before the epoch. An agent whose join timeout passes
first takes the maximum over the stamps it has; the missing agents are then claimed lost by the
dispatchers (the team goes on without them or fails, as the plan allows). An agent that hears a
status with an epoch already fixed adopts it; if that epoch is less than D away (it joins a running
team, e.g. after a restart) it recovers the history from the executions and loss claims every live
agent keeps (transient-local) and, once every peer topic is matched and 2 D more have passed,
resumes as a dispatcher (``Dispatcher.resume``) unless a loss claim names it or its own robot was
mid-activity when it died; then it stays an observer, and says why.

Plan time is ``(ROS time - epoch)`` in seconds; with ``use_sim_time`` the ROS time is /clock's.
Each agent also relays every execution it applies (not only its own) on the executions topic, so
the kept history of any live agent is the whole history.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import signal
import sys
import time as _wall
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from action_msgs.msg import GoalStatus
from builtin_interfaces.msg import Time as TimeMsg
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.action import ActionClient
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from chaski_core import protocol as p
from chaski_core.dispatch import CandidateTable, Dispatcher, Output
from chaski_core.errors import ChaskiError
from chaski_core.plan import load_plan
from chaski_core.trace import Trace, trace_to_dict
from chaski_msgs_py.action import ExecuteActivity
from chaski_msgs_py.msg import AgentStatus, Claim, Execution, FinishWindow, Heartbeat, LossClaim, Ready

from . import qos, topics
from .cache import default_cache_dir, table_for
from .convert import DROP_KINDS, PROTOCOL_VERSION, BadMessage, classify, from_ros, to_ros
from .fresh_clock import FreshClock

__all__ = ["AgentNode", "main", "epoch_rule", "time_msg", "msg_ns"]

_ROS_TYPE = {
    topics.CLAIMS: Claim,
    topics.EXECUTIONS: Execution,
    topics.READY: Ready,
    topics.HEARTBEATS: Heartbeat,
    topics.LOSS_CLAIMS: LossClaim,
}
_TOPIC_OF = {p.Claim: topics.CLAIMS, p.Execution: topics.EXECUTIONS, p.Ready: topics.READY, p.Heartbeat: topics.HEARTBEATS}
_TOPIC_OF[p.LossClaim] = topics.LOSS_CLAIMS


def epoch_rule(ready_stamps_ns: Sequence[int], start_lead: float) -> int:
    """The epoch (ROS time, ns) every agent computes from the same ready stamps."""
    return max(ready_stamps_ns) + round(start_lead * 1e9)


def time_msg(ns: int) -> TimeMsg:
    return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def msg_ns(t: TimeMsg) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _desc(text: str, kind: int, read_only: bool = False) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, type=kind, read_only=read_only)


_S, _D, _B = ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_BOOL


class AgentNode(LifecycleNode):
    """One agent of a plan: its dispatcher over DDS, its robot behind the ExecuteActivity action."""

    def __init__(self, node_name: str, namespace: str, overrides: list[Parameter] | None = None) -> None:
        super().__init__(node_name, namespace=namespace, parameter_overrides=overrides or [])
        self.declare_parameter("name", node_name, _desc("agent name (one of the plan's agents)", _S))
        self.declare_parameter("plan", "", _desc("chaski-plan/1 file", _S))
        self.declare_parameter("compiled", "", _desc("chaski-compiled/1 file (empty: cache or compile)", _S))
        self.declare_parameter("cache_dir", str(default_cache_dir()), _desc("compiled plans cached by plan hash", _S))
        self.declare_parameter("settle", 0.05, _desc("claim settle interval D, seconds of plan time", _D))
        self.declare_parameter("heartbeat", 0.5, _desc("heartbeat period, seconds", _D))
        self.declare_parameter("loss_timeout", 2.0, _desc("a peer silent this long is claimed lost, seconds", _D))
        self.declare_parameter("join_timeout", 30.0, _desc("start without agents still missing after this, seconds", _D))
        self.declare_parameter("start_lead", 0.0, _desc("epoch = max(ready stamps) + this (0: max(1, 4 settle))", _D))
        self.declare_parameter("trace", "", _desc("write the history here as chaski-trace/1 at the end", _S))
        self.declare_parameter("autostart", True, _desc("walk the node to active at start", _B))
        self.declare_parameter("exit_when_done", True, _desc("shut the process down once the plan is over", _B))
        self.declare_parameter("namespace", namespace, _desc("the team's namespace", _S, read_only=True))
        self.agent = str(self.get_parameter("name").value)
        sim = bool(self.get_parameter("use_sim_time").value)
        self.fresh: FreshClock | None = FreshClock(node_name) if sim else None
        self.finalized = False
        self._reset()

    # ------------------------------------------------------------------ state

    def _reset(self) -> None:
        self.table: CandidateTable | None = None
        self.disp: Dispatcher | None = None
        self.state = "unconfigured"
        self.ready_ns = 0
        self.epoch_ns = 0
        self.activated_wall = 0.0
        self.peers_status: dict[str, AgentStatus] = {}
        self.buffer: list[tuple[float, p.Message]] = []
        self.counts = dict.fromkeys(DROP_KINDS, 0)
        self.logged_kinds: set[str] = set()
        self.status_after_drop = -math.inf
        self.claim_wall: dict[str, dict[str, float]] = {"sent": {}, "received": {}}
        self.last_error = ""
        self.published: set[str] = set()
        self.observed: dict[str, tuple[float, str]] = {}
        self.goal_handle: Any = None
        self.goal_activity: str | None = None
        self.goal_window: tuple[float, float] | None = None
        self.robot_note: dict[str, str] = {}
        self.wake_timer: Any = None
        self.wake_at: float | None = None
        self.pubs: dict[str, Any] = {}
        self.subs: list[Any] = []
        self.own_timers: list[Any] = []
        self.action: Any = None
        self.trace_written = False
        self.done_wall: float | None = None
        self.logged_events: set[str] = set()
        self.last_now = -math.inf
        self.wake_slack = 0.0
        self.late_wakes = 0
        self.result_wait: tuple[str, Any, Any, float] | None = None
        self.result_retries = 0
        self.status_seen: dict[str, float] = {}
        self.results_seen: set[str] = set()
        self.recover_from: tuple[float, float] | None = None  # plan and wall time the peers were matched
        self.resumed = False
        self.call_stats: dict[str, float] = {"calls": 0, "slow": 0, "max_wall_s": 0.0}
        self.slow_call = 0.05  # seconds of wall time: a call longer than this is logged

    def ros_now_ns(self) -> int:
        """ROS time now; with sim time the freshest /clock (see ``fresh_clock``), never behind the node's."""
        ns = self.get_clock().now().nanoseconds
        return max(ns, self.fresh.now_ns()) if self.fresh is not None else ns

    def plan_now(self) -> float:
        return (self.ros_now_ns() - self.epoch_ns) * 1e-9

    # ------------------------------------------------------------------ lifecycle

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            plan_file = str(self.get_parameter("plan").value)
            if not plan_file:
                raise ChaskiError("parameter 'plan' is empty: give the plan file")
            plan = load_plan(plan_file)
            if self.agent not in plan.agents:
                raise ChaskiError(f"agent {self.agent!r} is not one of the plan's agents {list(plan.agents)}")
            t0 = _wall.perf_counter()
            self.table, source = table_for(
                plan, Path(str(self.get_parameter("cache_dir").value)), str(self.get_parameter("compiled").value) or None
            )
            self.settle = float(self.get_parameter("settle").value)
            lead = float(self.get_parameter("start_lead").value)
            self.start_lead = lead if lead > 0 else max(1.0, 4 * self.settle)
            self.disp = Dispatcher(
                self.table,
                self.agent,
                settle=self.settle,
                heartbeat=float(self.get_parameter("heartbeat").value),
                loss_timeout=float(self.get_parameter("loss_timeout").value),
            )
            # warm the table's caches (D-aware bounds per D, claim stacks) on a throwaway dispatcher
            # walked through the epoch, so the real one's first calls near the epoch are fast
            w0 = _wall.perf_counter()
            scratch = Dispatcher(self.table, self.agent, settle=self.settle, heartbeat=1.0, loss_timeout=1e9)
            scratch.start(-2 * self.settle)
            scratch.tick(-self.settle)
            warm = _wall.perf_counter() - w0
        except (ChaskiError, OSError) as exc:
            self.get_logger().error(f"configure failed: {exc}")
            self.last_error = str(exc)
            return TransitionCallbackReturn.FAILURE
        t = self.table
        self.get_logger().info(
            f"plan {plan.name!r} ({t.plan_hash[:19]}), compiled form from {source} in {_wall.perf_counter() - t0:.2f} s; "
            f"{t.K} candidates, {t.n} events; caches warmed in {warm:.2f} s"
        )
        self.agents = frozenset(t.agents)
        self.events = frozenset(t.events)
        for name, ros_type in _ROS_TYPE.items():
            prof = qos.for_topic(name, t.n)
            self.pubs[name] = self.create_publisher(ros_type, name, prof)
            self.subs.append(self.create_subscription(ros_type, name, functools.partial(self._on_peer, name), prof))
        self.pubs[topics.STATUS] = self.create_publisher(AgentStatus, topics.STATUS, qos.status())
        self.subs.append(self.create_subscription(AgentStatus, topics.STATUS, self._on_status, qos.status()))
        self.pubs["window"] = self.create_publisher(FinishWindow, topics.finish_window(self.agent), qos.finish_window())
        self.action = ActionClient(self, ExecuteActivity, topics.execute_activity(self.agent))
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
        self._publish_status()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_dispatching("deactivated")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._teardown()
        self._reset()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_dispatching("shut down")
        self._teardown()
        self.finalized = True
        return TransitionCallbackReturn.SUCCESS

    def _teardown(self) -> None:
        for tm in [*self.own_timers, *([self.wake_timer] if self.wake_timer else [])]:
            self.destroy_timer(tm)
        for s in self.subs:
            self.destroy_subscription(s)
        for pub in self.pubs.values():
            self.destroy_publisher(pub)
        if self.action is not None:
            self.action.destroy()
        self.own_timers, self.subs, self.pubs, self.action, self.wake_timer = [], [], {}, None, None

    def _stop_dispatching(self, why: str) -> None:
        self._cancel_goal()
        if self.state in ("dispatching", "observer", "joining", "ready", "recovering"):
            role = self.state
            self.state = "stopped"
            self.last_error = self.last_error or why
            self._write_trace(role)
            self._publish_status()

    # ------------------------------------------------------------------ joining

    def _status_msg(self) -> AgentStatus:
        t, d = self.table, self.disp
        s = AgentStatus()
        s.protocol_version = PROTOCOL_VERSION
        s.plan_hash = t.plan_hash if t else ""
        s.sender = self.agent
        s.state = self.state
        s.ready_stamp = time_msg(self.ready_ns)
        s.epoch = time_msg(self.epoch_ns)
        s.time = self.plan_now() if self.epoch_ns else math.nan
        if d is not None:
            s.candidates_alive = int(d.alive.sum())
            s.events_executed = len(d.history()) if self.state != "observer" else len(self.observed)
            s.duplicates = d.stats.duplicates
            s.late_claims = d.stats.late_claims
            s.divergences = d.stats.divergences
        s.events_total = t.n if t else 0
        for kind in DROP_KINDS:
            setattr(s, f"dropped_{kind}", self.counts[kind])
        s.last_error = self.last_error
        return s

    def _publish_status(self) -> None:
        if topics.STATUS in self.pubs:
            self.pubs[topics.STATUS].publish(self._status_msg())

    def _on_status(self, s: AgentStatus) -> None:
        if s.sender == self.agent or self.table is None:
            return
        if s.protocol_version != PROTOCOL_VERSION or s.plan_hash != self.table.plan_hash:
            self._drop("foreign_hash" if s.protocol_version == PROTOCOL_VERSION else "malformed", f"status from {s.sender!r}")
            return
        if s.sender not in self.agents:
            self._drop("unknown_sender", f"status from {s.sender!r}")
            return
        self.peers_status[s.sender] = s
        if self.state == "observer":
            self._observer_maybe_done()

    def _matched(self) -> bool:
        peers = len(self.agents) - 1
        return all(self.pubs[n].get_subscription_count() >= peers + 1 for n in _ROS_TYPE) and self.action.server_is_ready()

    def _join_step(self) -> None:
        self._result_watchdog()
        if self.state == "recovering":
            self._recover_step()
            return
        if self.state not in ("joining", "ready") or self.ros_now_ns() == 0:
            return  # before the first /clock message ROS time is 0
        fixed = [msg_ns(s.epoch) for s in self.peers_status.values() if msg_ns(s.epoch) > 0]
        if fixed:
            self._fix_epoch(min(fixed), "adopted from a peer")
            return
        if self.state == "joining" and set(self.peers_status) >= self.agents - {self.agent} and self._matched():
            self.ready_ns = self.ros_now_ns()
            self.state = "ready"
            self._publish_status()
        stamps = {a: msg_ns(s.ready_stamp) for a, s in self.peers_status.items() if msg_ns(s.ready_stamp) > 0}
        if self.ready_ns:
            stamps[self.agent] = self.ready_ns
        if set(stamps) >= self.agents:
            self._fix_epoch(epoch_rule(list(stamps.values()), self.start_lead), "every agent ready")
        elif _wall.monotonic() - self.activated_wall > float(self.get_parameter("join_timeout").value) and stamps:
            missing = sorted(self.agents - set(stamps))
            self.last_error = f"join timeout: starting without {', '.join(missing)}"
            self.get_logger().warning(self.last_error)
            if not self.ready_ns:
                self.ready_ns = self.ros_now_ns()
                stamps[self.agent] = self.ready_ns
            self._fix_epoch(epoch_rule(list(stamps.values()), self.start_lead), "join timeout")

    def _fix_epoch(self, epoch_ns: int, why: str) -> None:
        assert self.disp is not None
        self.epoch_ns = epoch_ns
        self.wake_slack = self.settle / 2
        now = self._now()
        if now < -(self.settle + 1e-3):
            self.state = "dispatching"
            self.get_logger().info(f"epoch fixed ({why}) at ROS time {epoch_ns * 1e-9:.3f}; starting at plan time {now:.3f}")
            self._handle(self._call(self.disp.start, now), now)
            buffered, self.buffer = self.buffer, []
            for _, msg in buffered:
                if self.state == "dispatching":
                    self._feed(msg)
        else:
            self.state = "recovering"
            self.get_logger().info(
                f"joined a running team (epoch {why}, plan time now {now:.3f}): recovering the history from the peers' executions"
            )
        self._publish_status()

    def _lost_claim(self) -> p.LossClaim | None:
        """The first loss claim naming this agent heard (loss claims are always granted)."""
        mine = [m for _, m in self.buffer if isinstance(m, p.LossClaim) and m.lost == self.agent]
        return min(mine, key=lambda m: m.time) if mine else None

    def _recover_step(self) -> None:
        """A restart into a running team: resume dispatching unless declared lost or its robot was busy.

        Waits until every peer topic is matched, then 2 D more of plan time (and half a second of
        wall time): every execution for times up to now - D has arrived by then, and every claim
        for a later time was sent after the matching, so it was heard (the settle assumption).
        """
        assert self.disp is not None
        lost = self._lost_claim()
        if lost is not None:
            self._observe(f"declared lost at {lost.time:.3f} (claimed by {lost.sender}) before this restart")
            return
        if self.recover_from is None:
            if self._matched():
                self.recover_from = (self.plan_now(), _wall.monotonic())
            return
        if self.plan_now() < self.recover_from[0] + 2 * self.settle + 1e-3 or _wall.monotonic() < self.recover_from[1] + 0.5:
            return
        now = self._now()
        through = now - self.settle
        history = [m for _, m in self.buffer if isinstance(m, (p.Execution, p.LossClaim)) and m.time <= through]
        recent = [m for _, m in self.buffer if not (isinstance(m, (p.Execution, p.LossClaim)) and m.time <= through)]
        self.buffer = []
        out = self._call(self.disp.resume, history, through, now, self.ros_now_ns(), recent)
        d, t = self.disp, self.table
        assert t is not None
        if d.failure is not None:
            self._observe(f"cannot resume from the recovered history: {d.failure}")
            return
        if d.running is not None:
            # its goal died with the old process: the robot may still be working, and this agent
            # cannot tell when it will be done; the peers declare it lost and go on where they can
            self._observe(f"its robot was running {t.activities[d.running]} when it died (started, not ended)")
            return
        hist = d.history()
        self.logged_events |= set(hist)
        self.published |= set(hist)
        self.state = "dispatching"
        self.resumed = True
        self.get_logger().info(
            f"resumed as a dispatcher at plan time {now:.3f}: {len(hist)} events recovered (through {through:.3f}), "
            "not declared lost, robot idle"
        )
        self._handle(out, now)
        self._publish_status()

    def _observe(self, why: str) -> None:
        """Stay (or become) an observer of the running team, and say why."""
        self.state = "observer"
        self.get_logger().warning(f"{why}: cannot dispatch, observing; the history is recovered from the peers' executions")
        self.last_error = f"observer: {why}"
        self._cancel_goal()
        if self.wake_timer is not None:
            self.destroy_timer(self.wake_timer)
            self.wake_timer = None
        if self.disp is not None:
            self.observed.update(self.disp.history())
        for _, msg in self.buffer:
            if isinstance(msg, p.Execution):
                self.observed.setdefault(msg.event, (msg.time, msg.agent))
        self.buffer = []
        self._observer_maybe_done()
        self._publish_status()

    # ------------------------------------------------------------------ messages

    def _drop(self, kind: str, detail: str) -> None:
        self.counts[kind] += 1
        self.last_error = f"dropped {kind}: {detail}"
        if kind not in self.logged_kinds:
            self.logged_kinds.add(kind)
            self.get_logger().warning(f"dropping {kind} input (logged once per kind, counted in status): {detail}")
        # a flood of bad input must not become a flood of status: at most 5 a second for drops
        if _wall.monotonic() - self.status_after_drop > 0.2:
            self.status_after_drop = _wall.monotonic()
            self._publish_status()

    def _on_peer(self, topic: str, ros: Any) -> None:
        if self.table is None:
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
            # wall stamps of claims, for the one-way delivery benchmark (one machine, one clock)
            self.claim_wall["received"].setdefault(f"{msg.sender}:{msg.seq}", _wall.time())
        if self.state == "dispatching" and self.resumed and isinstance(msg, p.LossClaim) and msg.lost == self.agent:
            # the peers drop what a lost agent says from now on: dispatching on would diverge
            self._observe(f"declared lost at {msg.time:.3f} (claimed by {msg.sender}) after resuming")
        elif self.state == "dispatching":
            self._feed(msg)
        elif self.state == "observer":
            if isinstance(msg, p.Execution) and msg.event not in self.observed:
                self.observed[msg.event] = (msg.time, msg.agent)
                self.get_logger().info(f"observed {msg.event} at {msg.time:.3f} by {msg.agent}")
                self._observer_maybe_done()
        elif self.state in ("joining", "ready", "recovering"):
            self.buffer.append((_wall.monotonic(), msg))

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

    def _call(self, fn: Any, *args: Any) -> Output:
        """One dispatcher call, timed (wall: sim time stands still while the executor is busy)."""
        w0 = _wall.perf_counter()
        out: Output = fn(*args)
        wall = _wall.perf_counter() - w0
        self.call_stats["calls"] += 1
        self.call_stats["max_wall_s"] = max(self.call_stats["max_wall_s"], wall)
        if wall > self.slow_call:
            self.call_stats["slow"] += 1
            self.get_logger().warning(f"a dispatcher call ({fn.__name__}) took {wall * 1e3:.0f} ms wall")
        return out

    def _publish(self, msg: p.Message) -> None:
        self.pubs[_TOPIC_OF[type(msg)]].publish(to_ros(msg))

    def _handle(self, out: Output, now: float) -> None:
        """Publish what the dispatcher said, command the robot, relay new executions, set the wake-up."""
        d, t = self.disp, self.table
        assert d is not None and t is not None
        for msg in out.messages:
            if isinstance(msg, p.Execution):
                self.published.add(msg.event)
            self._publish(msg)
            if isinstance(msg, p.Claim):
                self.claim_wall["sent"][str(msg.seq)] = _wall.time()
        hist = d.history()
        new = sorted((v[0], e) for e, v in hist.items() if e not in self.logged_events)
        for tm, e in new:
            self.logged_events.add(e)
            self.get_logger().info(f"executed {e} at {tm:.3f} by {hist[e][1]}")
            if e not in self.published:
                self.published.add(e)
                self._publish(p.Execution(self.agent, t.plan_hash, e, tm, hist[e][1]))
        for cmd in out.commands:
            self._command(cmd)
        if new:
            self._publish_status()
        if d.finished:
            self._over()
            return
        self._set_wake(out.wake_at, now)

    def _set_wake(self, wake_at: float | None, now: float) -> None:
        """The one timer, set to the dispatcher's ``wake_at`` (plan time)."""
        if wake_at == self.wake_at and self.wake_timer is not None:
            return
        if self.wake_timer is not None:
            self.destroy_timer(self.wake_timer)
            self.wake_timer = None
        self.wake_at = wake_at
        if wake_at is None:
            return
        self.wake_timer = self.create_timer(max(1e-4, wake_at - now), self._on_wake)

    def _on_wake(self) -> None:
        if self.state != "dispatching" or self.disp is None or self.wake_at is None:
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
        a fixed-time event exactly D ahead, the epoch above all); the lateness eats into D, which
        must cover it plus the delivery. Later than ``wake_slack``, it ticks at ``now``.
        """
        target = self.wake_at
        if target is None or target > now or self.disp is None:
            return
        if self.wake_timer is not None:
            self.destroy_timer(self.wake_timer)
            self.wake_timer = None
        self.wake_at = None
        at = max(target, self.last_now) if now - target < self.wake_slack else now
        self.late_wakes += at == now and now - target >= self.wake_slack
        self.last_now = max(self.last_now, at)
        self._handle(self._call(self.disp.tick, at), at)

    # ------------------------------------------------------------------ robot

    def _command(self, cmd: p.Command) -> None:
        t = self.table
        assert t is not None
        if isinstance(cmd, p.StartActivity):
            if cmd.finish_lo == cmd.time and cmd.finish_hi == cmd.time:
                return  # instantaneous: begun and finished at one instant, nothing for the robot to do
            goal = ExecuteActivity.Goal()
            goal.protocol_version = PROTOCOL_VERSION
            goal.plan_hash = t.plan_hash
            goal.agent = self.agent
            goal.activity = cmd.activity
            goal.epoch = time_msg(self.epoch_ns)
            goal.start_time = cmd.time
            goal.finish_lo = cmd.finish_lo
            goal.finish_hi = cmd.finish_hi if math.isfinite(cmd.finish_hi) else 1e300
            self.get_logger().info(f"robot: start {cmd.activity}, finish in [{cmd.finish_lo:.3f}, {cmd.finish_hi:.3f}]")
            self.goal_activity = cmd.activity
            self.goal_window = (cmd.finish_lo, cmd.finish_hi)
            fut = self.action.send_goal_async(goal)
            fut.add_done_callback(lambda f, a=cmd.activity: self._goal_response(a, f))
        elif isinstance(cmd, p.FinishWindow):
            w = FinishWindow()
            w.protocol_version = PROTOCOL_VERSION
            w.plan_hash = t.plan_hash
            w.agent = self.agent
            w.activity = cmd.activity
            w.lo, w.hi = cmd.lo, cmd.hi if math.isfinite(cmd.hi) else 1e300
            if self.goal_activity == cmd.activity:
                self.goal_window = (cmd.lo, cmd.hi)
            self.pubs["window"].publish(w)
        elif isinstance(cmd, p.EndActivity) and self.goal_activity == cmd.activity:
            self.goal_activity = None
            self.goal_handle = None

    def _goal_response(self, activity: str, fut: Any) -> None:
        handle = fut.result()
        if handle is None or not handle.accepted:
            self._robot_failed(activity, "the robot rejected the goal")
            return
        if self.goal_activity == activity:
            self.goal_handle = handle
        self._ask_result(activity, handle)

    def _ask_result(self, activity: str, handle: Any) -> None:
        fut = handle.get_result_async()
        self.result_wait = (activity, handle, fut, _wall.monotonic())
        fut.add_done_callback(lambda f: self._goal_result(activity, f))

    def _result_watchdog(self) -> None:
        """Go by the goal's status when its result does not come.

        Under load the result's service response can be lost (the server's response writer has not
        yet discovered this client's reader; also ros2/rclpy#1123); the action's status topic still
        says the goal succeeded or aborted, and that is the action protocol's own word for it.
        """
        if self.result_wait is None:
            return
        activity, handle, fut, _asked = self.result_wait
        terminal = handle.status in (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_ABORTED)
        if fut.done():
            self.result_wait = None
        elif terminal and self.status_seen.setdefault(activity, _wall.monotonic()) < _wall.monotonic() - 0.1:
            self.result_retries += 1
            self.result_wait = None
            self.get_logger().warning(f"robot: {activity} is over by its status, its result did not come; going by the status")
            done = Future()
            res = ExecuteActivity.Impl.GetResultService.Response()
            res.status = handle.status
            res.result.success = handle.status == GoalStatus.STATUS_SUCCEEDED
            res.result.message = "" if res.result.success else "aborted (by the goal status; no result received)"
            done.set_result(res)
            self._goal_result(activity, done)

    def _goal_result(self, activity: str, fut: Any) -> None:
        res = fut.result()
        if self.state != "dispatching" or self.disp is None or activity in self.results_seen:
            return
        self.results_seen.add(activity)
        self.result_wait = None
        if res.status == GoalStatus.STATUS_SUCCEEDED and res.result.success:
            now = self._now()
            self._handle(self._call(self.disp.on_robot_done, activity, now), now)
        elif res.status == GoalStatus.STATUS_CANCELED:
            return
        else:
            self._robot_failed(activity, res.result.message or f"goal ended with status {res.status}")

    def _robot_failed(self, activity: str, why: str) -> None:
        self.robot_note[activity] = why
        self.last_error = f"robot failed {activity}: {why}"
        self.get_logger().error(f"{self.last_error}; the plan goes on only where a candidate allows it")
        self._publish_status()

    def _cancel_goal(self) -> None:
        if self.goal_handle is not None:
            self.get_logger().info(f"cancelling the robot's goal {self.goal_activity}")
            self.goal_handle.cancel_goal_async()
            self.goal_handle = None

    # ------------------------------------------------------------------ the end

    def _over(self) -> None:
        d = self.disp
        assert d is not None
        if self.done_wall is not None:
            return
        if self.wake_timer is not None:
            self.destroy_timer(self.wake_timer)
            self.wake_timer = None
        if d.done:
            self.state = "done"
            self.get_logger().info(f"plan completed: {len(d.history())} events")
        else:
            self.state = "failed"
            why = d.failure or "unknown"
            hi = self.goal_window[1] if self.goal_window else math.inf
            if self.goal_activity is not None and self.goal_activity not in self.robot_note and self.last_now > hi:
                self.robot_note[self.goal_activity] = f"no answer from the robot inside its finish window (due by {hi:.3f})"
            notes = "; ".join(f"robot failed {a}: {w}" for a, w in self.robot_note.items())
            self.last_error = f"{why}" + (f" ({notes})" if notes else "")
            self.get_logger().error(f"plan failed: {self.last_error}")
            self._cancel_goal()
        self._write_trace()
        self._publish_status()
        self.done_wall = _wall.monotonic()

    def _observer_maybe_done(self) -> None:
        others = [s for a, s in self.peers_status.items() if a != self.agent]
        over = len(self.observed) == (self.table.n if self.table else -1) or (
            others and all(s.state in ("done", "failed", "stopped") for s in others)
        )
        if over and self.done_wall is None:
            self.get_logger().info(f"observer: history recovered, {len(self.observed)} events")
            self._write_trace()
            self._publish_status()
            self.done_wall = _wall.monotonic()

    def _write_trace(self, role: str | None = None) -> None:
        path = str(self.get_parameter("trace").value)
        if not path or self.trace_written or self.table is None or self.disp is None:
            return
        self.trace_written = True
        d, t = self.disp, self.table
        role = role or self.state
        hist = self.observed if role == "observer" else d.history()
        assignments = {a.id: hist[a.start][1] for a in t.plan.activities if a.start in hist}
        doc = trace_to_dict(
            Trace(t.plan.name, hist, assignments),
            agent=self.agent,
            role="observer" if role == "observer" else "dispatcher",
            completed=self.state == "done" or (role == "observer" and len(hist) == t.n),
            reason=None if self.state == "done" else self.last_error,
            epoch_ros_time=self.epoch_ns * 1e-9,
            stats=vars(d.stats).copy(),
            dropped=dict(self.counts),
            robot=dict(self.robot_note),
            claim_wall=self.claim_wall,
            calls={**self.call_stats, "late_wakes": self.late_wakes, "result_retries": self.result_retries},
        )
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(path + ".tmp")
        tmp.write_text(json.dumps(doc, indent=1))
        tmp.replace(path)

    def begin(self) -> int:
        """Walk to active if ``autostart``; 0, or 2 if the plan could not be configured."""
        if bool(self.get_parameter("autostart").value):
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                return 2
            self.trigger_activate()
        return 0

    def stop(self, why: str) -> None:
        self._stop_dispatching(why)

    def exit_code(self) -> int:
        return 0 if self.state in ("done", "observer") else 1

    def should_exit(self) -> bool:
        return self.finalized or (
            self.done_wall is not None
            and bool(self.get_parameter("exit_when_done").value)
            and _wall.monotonic() - self.done_wall > 1.0  # linger: let the last messages go out
        )


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="chaski agent", description="run one agent of a plan as a managed ROS 2 node")
    ap.add_argument("--name", help="agent name (default: the 'name' parameter)")
    ap.add_argument("--plan", help="chaski-plan/1 file")
    ap.add_argument("--compiled", help="chaski-compiled/1 file (default: cache by plan hash, or compile)")
    ap.add_argument("--cache-dir", help="where compiled plans are cached")
    ap.add_argument("--settle-ms", type=float, help="claim settle interval D in ms of plan time")
    ap.add_argument("--heartbeat", type=float, help="heartbeat period, s")
    ap.add_argument("--loss-timeout", type=float, help="loss timeout, s")
    ap.add_argument("--join-timeout", type=float, help="join timeout, s (wall)")
    ap.add_argument("--trace", help="write the history here (chaski-trace/1)")
    ap.add_argument("--namespace", default=topics.DEFAULT_NAMESPACE, help="the team's namespace (default chaski)")
    ap.add_argument("--use-sim-time", action="store_true", help="follow /clock")
    ap.add_argument("--no-autostart", action="store_true", help="stay unconfigured until told by lifecycle services")
    return ap


def main(argv: list[str] | None = None) -> int:
    """``chaski agent`` / ``ros2 run chaski_ros agent``: the Jazzy node main."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args = argv[argv.index("--ros-args") :] if "--ros-args" in argv else []
    mine = argv[: len(argv) - len(ros_args)]
    args = _parser().parse_args(mine)
    overrides: list[Parameter] = []
    for key, val in (
        ("name", args.name),
        ("plan", args.plan),
        ("compiled", args.compiled),
        ("cache_dir", args.cache_dir),
        ("settle", None if args.settle_ms is None else args.settle_ms / 1000.0),
        ("heartbeat", args.heartbeat),
        ("loss_timeout", args.loss_timeout),
        ("join_timeout", args.join_timeout),
        ("trace", args.trace),
    ):
        if val is not None:
            overrides.append(Parameter(key, value=val))
    if args.use_sim_time:
        overrides.append(Parameter("use_sim_time", value=True))
    if args.no_autostart:
        overrides.append(Parameter("autostart", value=False))
    rclpy.init(args=["chaski_agent", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    return spin_until(lambda: AgentNode(args.name or "agent", args.namespace.strip("/"), overrides))


def spin_until(make: Any) -> int:
    """The Jazzy node main around an ``AgentNode`` (or a node with the same ``should_exit``/``stop``):
    SIGINT and SIGTERM stop it cleanly, its goal cancelled and its trace written first."""
    stop: list[int] = []

    def on_signal(signum: int, _frame: Any) -> None:
        stop.append(signum)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = None
    code = 0
    try:
        node = make()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        code = node.begin()
        while code == 0 and rclpy.ok() and not stop and not node.should_exit():
            executor.spin_once(timeout_sec=0.05)
        if stop:
            node.stop("interrupted by signal")
            for _ in range(5):  # let the cancel request and the last status go out
                executor.spin_once(timeout_sec=0.02)
            code = 130
        elif code == 0:
            code = node.exit_code()
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    finally:
        if node is not None:
            fresh = getattr(node, "fresh", None)
            node.destroy_node()
            if fresh is not None:
                fresh.close()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
