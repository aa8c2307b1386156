"""The agent node's process behaviour on its own: parameters from a params file, clear errors for bad
configuration, a clean stop on SIGTERM (trace written, no traceback), the verbs through ``chaski``."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("chaski_msgs_py.msg")

from chaski_ros.launch import claim_domain

ROOT = Path(__file__).resolve().parent.parent
FIG2 = ROOT / "plans" / "paper_fig2.yaml"
CHASKI = Path(sys.executable).parent / "chaski"


@pytest.fixture
def env() -> Iterator[dict[str, str]]:
    d, lock = claim_domain()
    try:
        yield {**os.environ, "ROS_DOMAIN_ID": str(d), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    finally:
        lock.close()


def test_params_file_reaches_the_node_and_a_bad_plan_is_a_clear_error(tmp_path: Path, env: dict[str, str]) -> None:
    params = tmp_path / "params.yaml"
    missing = tmp_path / "no_such_plan.yaml"
    params.write_text(f"/chaski/left:\n  ros__parameters:\n    plan: {missing}\n    settle: 0.2\n")
    proc = subprocess.run(
        [str(CHASKI), "agent", "--name", "left", "--ros-args", "--params-file", str(params)],
        env=env, capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    out = proc.stdout + proc.stderr
    assert proc.returncode == 2, out
    assert "configure failed" in out and str(missing) in out
    assert "Traceback" not in out


def test_agent_not_in_the_plan_is_a_clear_error(env: dict[str, str]) -> None:
    proc = subprocess.run(
        [str(CHASKI), "agent", "--name", "mallory", "--plan", str(FIG2)],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 2, out
    assert "'mallory' is not one of the plan's agents ['left', 'right']" in out and "Traceback" not in out


def test_sigterm_stops_a_joining_agent_cleanly(tmp_path: Path, env: dict[str, str]) -> None:
    trace = tmp_path / "left.trace.json"
    log = tmp_path / "left.log"
    with open(log, "w") as f:
        proc = subprocess.Popen(
            [str(CHASKI), "agent", "--name", "left", "--plan", str(FIG2), "--trace", str(trace)], env=env, stdout=f, stderr=f
        )
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and "compiled form" not in log.read_text():
            time.sleep(0.1)  # configured and active: joining, waiting for 'right', who never comes
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    text = log.read_text()
    assert code == 130, text
    assert "Traceback" not in text
    doc = json.loads(trace.read_text())
    assert doc["completed"] is False and doc["events"] == {} and "interrupted by signal" in doc["reason"]


def test_an_agent_on_sim_time_with_no_clock_fails_with_the_reason_instead_of_waiting(tmp_path: Path, env: dict[str, str]) -> None:
    """Sim time and no /clock: plan time never passes and every sim-time timer stands still; a wall
    clock check ends the run after the join timeout (2 s here), trace written, exit 1."""
    trace = tmp_path / "left.trace.json"
    argv = [str(CHASKI), "agent", "--name", "left", "--plan", str(FIG2), "--trace", str(trace), "--use-sim-time"]
    t0 = time.monotonic()
    proc = subprocess.run([*argv, "--join-timeout", "2"], env=env, capture_output=True, text=True, timeout=120, check=False)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 1, text
    assert time.monotonic() - t0 < 60, "ended, but not by the clock check"
    assert "Traceback" not in text
    doc = json.loads(trace.read_text())
    assert doc["completed"] is False and "no /clock for" in doc["reason"] and "none heard yet" in doc["reason"], doc["reason"]


def test_an_agent_that_hears_no_peer_fails_at_the_join_timeout_instead_of_waiting(tmp_path: Path, env: dict[str, str]) -> None:
    """Wall time, no peer ever heard (the team not up, or its run over and its agents gone, as a
    restart after the end finds it): exit 1 with the reason in the trace, not a wait forever."""
    trace = tmp_path / "left.trace.json"
    argv = [str(CHASKI), "agent", "--name", "left", "--plan", str(FIG2), "--trace", str(trace), "--join-timeout", "2"]
    t0 = time.monotonic()
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=120, check=False)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 1, text
    assert time.monotonic() - t0 < 60
    assert "Traceback" not in text
    doc = json.loads(trace.read_text())
    assert doc["completed"] is False and doc["events"] == {}
    assert "join timeout: no peer (right) heard in 2 s" in doc["reason"], doc["reason"]


def test_ros_verbs_join_the_chaski_command() -> None:
    for verb in ("agent", "robot", "launch", "monitor"):
        proc = subprocess.run([str(CHASKI), verb, "--help"], capture_output=True, text=True, timeout=60, check=False)
        assert proc.returncode == 0 and f"chaski {verb}" in proc.stdout, (verb, proc.stderr)


def test_managed_node_walks_its_lifecycle_on_request(env: dict[str, str]) -> None:
    """With autostart off the node waits unconfigured; configure, activate, deactivate, cleanup and
    shutdown through the standard lifecycle services work and the process ends cleanly."""
    import rclpy
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    proc = subprocess.Popen(
        [str(CHASKI), "agent", "--name", "left", "--plan", str(FIG2), "--no-autostart"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]), args=[])
    node = rclpy.create_node("lifecycle_test", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        change = node.create_client(ChangeState, "/chaski/left/change_state")
        get = node.create_client(GetState, "/chaski/left/get_state")
        assert change.wait_for_service(timeout_sec=30) and get.wait_for_service(timeout_sec=30)

        def call(client: Any, req: Any) -> Any:
            fut = client.call_async(req)
            end = time.monotonic() + 60
            while not fut.done() and time.monotonic() < end:
                executor.spin_once(timeout_sec=0.1)
            assert fut.done()
            return fut.result()

        def state() -> str:
            return str(call(get, GetState.Request()).current_state.label)

        assert state() == "unconfigured"
        steps = [
            (Transition.TRANSITION_CONFIGURE, "inactive"),
            (Transition.TRANSITION_ACTIVATE, "active"),
            (Transition.TRANSITION_DEACTIVATE, "inactive"),
            (Transition.TRANSITION_CLEANUP, "unconfigured"),
        ]
        for tid, want in steps:
            assert call(change, ChangeState.Request(transition=Transition(id=tid))).success, tid
            assert state() == want
        assert call(change, ChangeState.Request(transition=Transition(id=Transition.TRANSITION_UNCONFIGURED_SHUTDOWN))).success
        out, _ = proc.communicate(timeout=30)  # finalized: the process ends by itself
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 1 and "Traceback" not in out, out  # 1: the plan never ran


def test_a_wake_up_counts_from_when_it_is_set_not_from_before_the_call_that_asked(env: dict[str, str]) -> None:
    """The dispatcher's ``wake_at`` comes back from a call that took wall time; a timer whose period
    counted from the time the call was given fired late by the call's length (a 106 ms start made
    the epoch's claim wake-up 106 ms late, more than D/2 at D = 200 ms: the epoch was never claimed)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from chaski_ros.agent import AgentNode

    rclpy.init(args=[], domain_id=int(env["ROS_DOMAIN_ID"]))
    node = None
    try:
        node = AgentNode("left", "wake_test")
        fired: list[float] = []
        node._on_wake = lambda: fired.append(node.plan_now())  # type: ignore[method-assign]
        node.epoch_ns = node.get_clock().now().nanoseconds
        began = node.plan_now() - 0.3  # the call that asked for the wake-up began 0.3 s ago
        target = node.plan_now() + 0.2
        node._set_wake(target, began)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        end = time.monotonic() + 10
        while not fired and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        assert fired, "the wake-up never fired"
        assert target - 0.005 <= fired[0] < target + 0.1, (fired[0], target)  # not target + 0.3
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def test_a_wake_up_already_due_fires_on_sim_time_that_stands_still(env: dict[str, str]) -> None:
    """A call that leaves work asks to be called again at its own time; on sim time a timer fired
    only when the node's clock took a later /clock message, so each slice of the work waited for
    one (0.1 s of plan time at rate 2: ten slices after a robot's finish put its end's claim past
    the deadline the peers held it to). Here no /clock ever comes: the due wake-up still fires."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from chaski_ros.agent import AgentNode

    rclpy.init(args=[], domain_id=int(env["ROS_DOMAIN_ID"]))
    node = None
    try:
        node = AgentNode("left", "wake_test", [Parameter("use_sim_time", value=True)])
        fired: list[float] = []
        node._on_wake = lambda: fired.append(time.monotonic())  # type: ignore[method-assign]
        assert node.plan_now() == 0.0  # sim time, and no /clock: it stands still at 0
        asked = time.monotonic()
        node._set_wake(0.0, 0.0)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        end = time.monotonic() + 3
        while not fired and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        assert fired, "a due wake-up waited for sim time to move"
        assert fired[0] - asked < 0.5
    finally:
        if node is not None:
            node.destroy_node()
            if node.fresh is not None:
                node.fresh.close()
        rclpy.try_shutdown()


@pytest.mark.parametrize(
    ("extra", "said"),
    [
        (("--grow", "5"), "grow 5: give 0 (no growth) or M > 0 with candidates N > 0"),
        (("--grow", "5", "--candidates", "4", "--grow-lead", "0"), "growth needs extra >= 1 and a finite lead > 0"),
    ],
)
def test_growth_without_drawn_candidates_or_with_no_lead_is_a_clear_error(
    env: dict[str, str], extra: tuple[str, ...], said: str
) -> None:
    proc = subprocess.run(
        [str(CHASKI), "agent", "--name", "left", "--plan", str(FIG2), *extra],
        env=env, capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    out = proc.stdout + proc.stderr
    assert proc.returncode == 2, out
    assert "configure failed" in out and said in out and "Traceback" not in out
