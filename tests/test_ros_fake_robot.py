"""The fake robot over real DDS (a separate ``chaski robot --fake`` process), on the re-attach
convention a restarted agent relies on (``chaski_ros.reattach``): the same goal sent again takes
the running job over (the old goal ends superseded) and, after the job ended, gets its outcome."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("chaski_msgs_py.action")

from rclpy.action import ActionClient  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402

from chaski_msgs_py.action import ExecuteActivity  # noqa: E402
from chaski_ros import topics  # noqa: E402
from chaski_ros.convert import PROTOCOL_VERSION, time_msg  # noqa: E402
from chaski_ros.launch import claim_domain  # noqa: E402


class Client:
    def __init__(self, domain: int) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("tester", namespace="chaski", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.action = ActionClient(self.node, ExecuteActivity, topics.execute_activity("c"))

    def spin_until(self, cond: Any, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            self.executor.spin_once(timeout_sec=0.02)
        return bool(cond())

    def send(self, goal: Any, accepted: bool = True) -> Any:
        fut = self.action.send_goal_async(goal)
        assert self.spin_until(fut.done, 10), "no answer to the goal"
        handle = fut.result()
        assert handle.accepted == accepted
        return handle

    def result(self, handle: Any, timeout: float = 20) -> Any:
        fut = handle.get_result_async()
        assert self.spin_until(fut.done, timeout), "no result"
        return fut.result()

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def robot(monkeypatch: pytest.MonkeyPatch) -> Iterator[Client]:
    domain, lock = claim_domain()
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    proc = subprocess.Popen([sys.executable, "-m", "chaski_ros.robot", "--fake", "--agent", "c"], env=env)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    client = Client(domain)
    try:
        assert client.action.wait_for_server(timeout_sec=30), "the fake robot's action never appeared"
        yield client
    finally:
        client.close()
        proc.terminate()
        proc.wait(10)
        lock.close()


def test_a_goal_sent_again_takes_the_running_job_over_then_gets_its_outcome(robot: Client) -> None:
    epoch = robot.node.get_clock().now().nanoseconds
    goal = ExecuteActivity.Goal()
    goal.protocol_version, goal.plan_hash, goal.agent, goal.activity = PROTOCOL_VERSION, "h", "c", "survey"
    goal.epoch = time_msg(epoch)
    goal.start_time, goal.finish_lo, goal.finish_hi = 0.0, 2.0, 2.5
    first = robot.send(goal)
    busy = ExecuteActivity.Goal()
    busy.protocol_version, busy.plan_hash, busy.agent, busy.activity = PROTOCOL_VERSION, "h", "c", "fetch"
    busy.epoch, busy.start_time, busy.finish_lo, busy.finish_hi = time_msg(epoch), 0.1, 1.0, 1.5
    assert not robot.send(busy, accepted=False).accepted  # another goal while one runs
    again = robot.send(goal)  # the restarted agent's: same activity, epoch and start
    old, new = robot.result(first), robot.result(again)
    assert not old.result.success and "superseded" in old.result.message
    assert new.result.success and 2.0 - 0.05 <= new.result.finish_time <= 2.5, new.result.finish_time
    late = robot.result(robot.send(goal), timeout=3)  # after the job's end: that outcome, at once
    assert late.result.success and late.result.finish_time == new.result.finish_time
    other = ExecuteActivity.Goal()
    other.protocol_version, other.plan_hash, other.agent, other.activity = PROTOCOL_VERSION, "h", "c", "survey"
    other.epoch = time_msg(epoch)
    other.start_time, other.finish_lo, other.finish_hi = 3.0, 3.5, 3.6  # another start: a new job
    res = robot.result(robot.send(other))
    assert res.result.success and res.result.finish_time >= 3.5 - 0.05
