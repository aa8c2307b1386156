"""The simulator node over real DDS: a separate ``chaski sim`` process serves both arms' actions.

The test process plays the two dispatchers (it sends the goals a dispatcher would send, on sim
time from the simulator's /clock) and checks what comes back against the goals' own windows,
then reports both agents done; the simulator must exit 0 after a passing world check.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("chaski_msgs_py.action")
pytest.importorskip("pybullet")

from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from chaski_core.compile import plan_hash  # noqa: E402
from chaski_core.plan import load_plan  # noqa: E402
from chaski_msgs_py.action import ExecuteActivity  # noqa: E402
from chaski_msgs_py.msg import AgentStatus, FinishWindow  # noqa: E402
from chaski_ros import qos, topics  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PLAN_PATH = ROOT / "plans" / "barrett_two_arm.yaml"
PLAN = load_plan(PLAN_PATH)
HASH = plan_hash(PLAN)
RATE = 8.0


class Dispatchers:
    """Stand-in for the two agents: goals, window updates and status on the team's topics."""

    def __init__(self, domain: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node(
            "tester", namespace="chaski", context=self.context, parameter_overrides=[Parameter("use_sim_time", value=True)]
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.clients = {a: ActionClient(self.node, ExecuteActivity, topics.execute_activity(a)) for a in PLAN.agents}
        self.windows = {
            a: self.node.create_publisher(FinishWindow, topics.finish_window(a), qos.finish_window()) for a in PLAN.agents
        }
        # one publisher per agent, as each agent has its own (the status topic keeps one message per writer)
        self.status = {a: self.node.create_publisher(AgentStatus, topics.STATUS, qos.status()) for a in PLAN.agents}
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.check: list[dict[str, Any]] = []
        self.node.create_subscription(String, "sim/world_check", lambda m: self.check.append(json.loads(m.data)), latched)
        self.feedback: list[float] = []
        self.epoch = 0.0

    def now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def spin_until(self, cond: Any, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return bool(cond())

    def send(
        self, agent: str, activity: str, lo_off: float | None = None, hi_off: float | None = None
    ) -> tuple[Any, float, float]:
        t = self.now() - self.epoch
        lo, hi = PLAN.activity(activity).options.get(agent, (4.0, 6.0))
        lo_abs, hi_abs = t + (lo if lo_off is None else lo_off), t + (hi if hi_off is None else hi_off)
        goal = ExecuteActivity.Goal()
        goal.protocol_version, goal.plan_hash, goal.agent, goal.activity = 1, HASH, agent, activity
        sec = int(self.epoch)
        goal.epoch = Time(sec=sec, nanosec=round((self.epoch - sec) * 1e9))
        goal.start_time, goal.finish_lo, goal.finish_hi = t, lo_abs, hi_abs
        self.sent = goal
        return self.send_goal(agent, goal), lo_abs, hi_abs

    def send_goal(self, agent: str, goal: Any) -> Any:
        fut = self.clients[agent].send_goal_async(goal, feedback_callback=lambda fb: self.feedback.append(fb.feedback.progress))
        assert self.spin_until(fut.done, 10), f"no answer to the goal {goal.activity}"
        return fut.result()

    def result(self, handle: Any, timeout: float = 30) -> Any:
        fut = handle.get_result_async()
        assert self.spin_until(fut.done, timeout), "no result"
        return fut.result()

    def done(self) -> None:
        for agent in PLAN.agents:
            msg = AgentStatus()
            msg.protocol_version, msg.plan_hash, msg.sender, msg.state = 1, HASH, agent, "done"
            self.status[agent].publish(msg)

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _start_sim(tmp_path: Path, domain: int, *extra: str) -> subprocess.Popen[str]:
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    cmd = [sys.executable, "-m", "chaski_sim.node", "--plan", str(PLAN_PATH), "--rate", str(RATE), "--out", str(tmp_path), *extra]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.fixture
def team(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    domain = random.Random(f"{os.getpid()} {tmp_path}").randrange(120, 200)  # one domain per test
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    procs: list[subprocess.Popen[str]] = []

    def start(*extra: str) -> tuple[Dispatchers, subprocess.Popen[str]]:
        sim = _start_sim(tmp_path, domain, *extra)
        procs.append(sim)
        d = Dispatchers(domain)
        disp.append(d)
        for client in d.clients.values():
            assert client.wait_for_server(timeout_sec=20), "the simulator's actions never appeared"
        assert d.spin_until(lambda: d.now() > 0, 10), "no /clock from the simulator"
        d.epoch = d.now()
        return d, sim

    disp: list[Dispatchers] = []
    yield start
    for d in disp:
        d.close()
    for p in procs:
        if p.poll() is None:
            p.terminate()
            p.wait(10)


def _inside(res: Any, lo: float, hi: float) -> bool:
    return lo - 1e-6 <= res.result.finish_time <= hi + 1e-6


def test_the_simulator_serves_the_scenario_and_passes_the_world_check(team: Any, tmp_path: Path) -> None:
    d, sim = team()
    # both arms work at once, as the dispatchers would have them
    rounds = [
        [("left", "loc1"), ("right", "loc3")],
        [("left", "loc2"), ("right", "loc4")],
        [("left", "pick_striped_left"), ("right", "pick_striped_right")],
        [("left", "give_left"), ("right", "take_left")],
        [("right", "give_right"), ("left", "take_right")],
    ]
    for i, pairs in enumerate(rounds):
        sent = [d.send(agent, activity) for agent, activity in pairs]
        if i == 1:  # a window update for a running goal: loc2 by left must now end in [9.2, 9.4] from its start
            handle, lo, _ = sent[0]
            assert handle.accepted
            msg = FinishWindow()
            msg.protocol_version, msg.plan_hash, msg.agent, msg.activity = 1, HASH, "left", "loc2"
            msg.lo, msg.hi = lo + 1.2, lo + 1.4
            d.windows["left"].publish(msg)
            sent[0] = (handle, msg.lo, msg.hi)
        for (handle, lo, hi), (_, activity) in zip(sent, pairs, strict=True):
            assert handle.accepted, activity
            res = d.result(handle)
            assert res.result.success, (activity, res.result.message)
            assert _inside(res, lo, hi), (activity, res.result.finish_time, lo, hi)
    assert d.feedback and max(d.feedback) <= 1.0 and min(d.feedback) >= 0.0
    d.done()
    assert sim.wait(30) == 0, sim.stdout.read() if sim.stdout else ""
    log = sim.stdout.read() if sim.stdout else ""
    assert "world check passed" in log
    report = json.loads((tmp_path / "world_check.json").read_text())
    assert report["ok"] and report["details"]["details"]["striped_left"]["bin"] == "right"
    for name in ("scene_start.png", "scene_end.png", "scene.gif"):
        assert (tmp_path / name).stat().st_size > 10_000, name


def test_bad_goals_are_rejected_and_a_slowed_arm_reports_lateness(team: Any, tmp_path: Path) -> None:
    d, sim = team("--slow", "left=1.5")
    handle, _, _ = d.send("left", "pick_striped_right", 4, 6)  # not an option of left
    assert not handle.accepted
    handle, _, hi = d.send("left", "loc1")
    res = d.result(handle)
    assert not res.result.success and "s after its window" in res.result.message
    assert res.result.finish_time > hi  # 1.5 x 8 s = 12 s > 10 s
    sim.send_signal(2)  # SIGINT: the simulator stops, checks the world (most balls still out) and says so
    assert sim.wait(30) == 1
    log = sim.stdout.read() if sim.stdout else ""
    assert "world check FAILED" in log and "ball3 is not in a bin" in log
    assert d.spin_until(lambda: bool(d.check), 5) or (tmp_path / "world_check.json").exists()


def test_a_goal_sent_again_re_attaches_to_the_running_motion_and_then_gets_its_outcome(team: Any) -> None:
    """The re-attach convention (``chaski_ros.reattach``) a restarted agent relies on: the same goal
    (activity, epoch, start) takes the running motion over, the old goal ends superseded; sent once
    more after the motion ended, it gets that outcome at once; another goal is still refused."""
    d, _ = team()
    first, lo, hi = d.send("left", "loc1")
    goal = d.sent
    assert first.accepted
    assert not d.send("left", "loc2")[0].accepted  # busy: a different goal
    again = d.send_goal("left", goal)
    assert again.accepted
    old, new = d.result(first), d.result(again)
    assert not old.result.success and "superseded" in old.result.message
    assert new.result.success and _inside(new, lo, hi), (new.result.message, new.result.finish_time, lo, hi)
    late = d.result(d.send_goal("left", goal), timeout=5)
    assert late.result.success and late.result.finish_time == new.result.finish_time


def test_a_stalled_physics_loop_pauses_sim_time_and_does_not_race_ahead(team: Any) -> None:
    """The rule of the clock process (``chaski_ros.pace.SimClock``): a simulator held for 3 s
    (SIGSTOP) goes on from where it was. Before, its loop stepped the physics as fast as it could
    until sim time was back at rate x wall time: a burst faster than the rate, in which the agents
    see each other's heartbeats too far apart in sim time."""
    d, sim = team()
    assert d.spin_until(lambda: False, 0.5) is False
    t0 = d.now()
    os.kill(sim.pid, signal.SIGSTOP)
    try:
        time.sleep(3.0)
    finally:
        os.kill(sim.pid, signal.SIGCONT)
    w0 = time.monotonic()
    d.spin_until(lambda: False, 1.5)
    gained = d.now() - t0
    # paused: about RATE x 1.5 s (12 s); catching up would have added most of RATE x 3 s (24 s) more
    assert gained < RATE * (time.monotonic() - w0 + 1.0), gained
    sim.send_signal(signal.SIGINT)
    sim.wait(30)
    log = sim.stdout.read() if sim.stdout else ""
    assert "sim time paused, not jumped" in log, log[-2000:]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--plan", "plans/three_agents.yaml"], "the Barrett workcell has two arms; the plan has 3 agents"),
        (["--plan", "plans/paper_fig2.yaml"], "motions: the simulator needs a motion for every activity; none for"),
        (["--plan", "plans/barrett_two_arm.yaml", "--slow", "left=abc"], "--slow 'left=abc': need ARM=FACTOR"),
        (["--plan", "plans/barrett_two_arm.yaml", "--slow", "middle=2"], "'middle' is not one of the plan's agents"),
        (["--plan", "plans/barrett_two_arm.yaml", "--rate", "0"], "--rate must be a positive number"),
    ],
)
def test_bad_command_lines_exit_2_with_the_reason(args: list[str], expected: str) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "chaski_sim.node", *args], cwd=ROOT, capture_output=True, text=True, timeout=60, check=False
    )
    assert run.returncode == 2 and expected in run.stderr, run.stderr
    assert "Traceback" not in run.stderr
