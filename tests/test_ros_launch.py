"""Headless integration tests over real DDS: ``chaski launch`` starts one OS process per agent, fake
robots behind the ExecuteActivity action and a /clock process, on an isolated ROS domain with
localhost discovery. Every verdict is checked again here against the plan's own semantics
(``check_trace``); every test has a timeout far above its normal run time and reaps its processes.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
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

from chaski_core.compile import plan_hash
from chaski_core.plan import load_plan
from chaski_core.trace import check_trace, load_trace
from chaski_ros.launch import claim_domain

ROOT = Path(__file__).resolve().parent.parent
FIG2 = ROOT / "plans" / "paper_fig2.yaml"
TWO_ARM = ROOT / "plans" / "barrett_two_arm.yaml"
THREE = ROOT / "plans" / "three_agents.yaml"
LONG_SURVEY = ROOT / "plans" / "three_agents_long_survey.yaml"
THREE_RESUME = ROOT / "plans" / "three_agents_resume.yaml"
# the three-agent runs: real-time rate through the /clock process (sim time), D = 0.4 s
THREE_RUN = ("--rate", "1", "--settle-ms", "400")


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("chaski-cache")


@pytest.fixture
def domain() -> Iterator[int]:
    d, lock = claim_domain()
    try:
        yield d
    finally:
        _reap(d)
        lock.close()


def _reap(domain: int) -> None:
    """SIGKILL any process of this test's domain still alive (ours: the domain is held by our lock)."""
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if f"ROS_DOMAIN_ID={domain}".encode() in env and b"chaski" in cmd:
            with contextlib.suppress(OSError):
                os.kill(int(pid), signal.SIGKILL)


def launch(
    plan: Path, out: Path, cache: Path, domain: int, *extra: str, timeout: float = 240.0
) -> tuple[int, dict[str, Any], str]:
    argv = [sys.executable, "-m", "chaski_ros.launch", str(plan), "--out", str(out), "--cache-dir", str(cache)]
    argv += ["--domain", str(domain), "--quiet", *extra]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        text, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)  # the launch stops its children
        try:
            text, _ = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            text, _ = proc.communicate()
        pytest.fail(f"chaski launch did not finish in {timeout} s:\n{text[-3000:]}")
    summary = json.loads((out / "launch.json").read_text()) if (out / "launch.json").is_file() else {}
    return proc.returncode, summary, text


def assert_identical_valid(plan: Path, traces: list[Path]) -> dict[str, tuple[float, str]]:
    p = load_plan(plan)
    loaded = [load_trace(t) for t in traces]
    for t, tr in zip(traces, loaded, strict=True):
        assert check_trace(p, tr) == [], t
        assert set(tr.events) == set(p.events), t
    assert all(tr.events == loaded[0].events for tr in loaded)
    return dict(loaded[0].events)


def stats(out: Path, name: str) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((out / f"{name}.trace.json").read_text())
    return doc


def restarted_c_observed(out: Path) -> str:
    """The three-agent team's traces identical and valid, c's restart an observer with the whole
    history; its log."""
    assert_identical_valid(THREE, [out / "a.trace.json", out / "b.trace.json", out / "c.restart.trace.json"])
    doc = stats(out, "c.restart")
    assert doc["role"] == "observer" and doc["completed"]
    return (out / "agent_c.restart.log").read_text()


def test_fig2_two_agents_faster_than_real_time(tmp_path: Path, cache: Path, domain: int) -> None:
    t0 = time.monotonic()
    # chaski monitor watches the same team from its own process; transient-local executions mean
    # it sees every event however late it joined
    monitor = subprocess.Popen(
        [sys.executable, "-m", "chaski_ros.monitor", "--domain", str(domain), "--until-done", "--duration", "200"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        code, _, text = launch(FIG2, tmp_path, cache, domain, "--rate", "2", "--settle-ms", "100", "--seed", "40")
        seen, _ = monitor.communicate(timeout=60)
    finally:
        if monitor.poll() is None:
            monitor.kill()
    assert code == 0, text[-3000:]
    summary = json.loads((tmp_path / "launch.json").read_text())
    assert summary["ok"] and set(summary["agents"]) == {"left", "right"}
    events = assert_identical_valid(FIG2, [tmp_path / "left.trace.json", tmp_path / "right.trace.json"])
    # faster than real time: the plan's span of plan time took less wall time than it lasts
    span = max(t for t, _ in events.values())
    assert time.monotonic() - t0 < span + 30
    for a in ("left", "right"):
        assert stats(tmp_path, a)["stats"]["divergences"] == 0
    for e, (_t, who) in events.items():
        assert f"{who:>10} executes {e}" in seen, (e, seen[-2000:])
    assert "left is done" in seen and "right is done" in seen


def test_six_balls_over_dds_on_candidates_drawn_from_the_diagram(tmp_path: Path, cache: Path, domain: int) -> None:
    """4,902,912 components: too many for the trie; both agents draw the same 300 from the decision
    diagram (``--candidates``) and dispatch them over DDS to one valid trace."""
    six = ROOT / "plans" / "barrett_two_arm_6balls.yaml"
    extra = ("--candidates", "300", "--rate", "2", "--settle-ms", "200", "--loss-timeout", "20")
    code, _, text = launch(six, tmp_path, cache, domain, *extra, timeout=300)
    assert code == 0, text[-3000:]
    assert_identical_valid(six, [tmp_path / "left.trace.json", tmp_path / "right.trace.json"])
    assert "300 of 4902912 components drawn from the decision diagram" in text  # the launch drew them once
    for a in ("left", "right"):
        assert "compiled form from table cache" in (tmp_path / f"agent_{a}.log").read_text()  # and each agent read them
        assert stats(tmp_path, a)["stats"]["divergences"] == 0


def test_six_balls_over_dds_growing_the_drawn_candidates_on_a_thread_beside_each_executor(
    tmp_path: Path, cache: Path, domain: int
) -> None:
    """The growing dispatcher in the node: both agents draw 100 more after each execution instant on
    a thread of their own, switch tables at the same plan times, and end in one valid trace."""
    six = ROOT / "plans" / "barrett_two_arm_6balls.yaml"
    extra = ("--candidates", "300", "--grow", "100", "--grow-lead", "2", "--rate", "2", "--settle-ms", "200")
    code, _, text = launch(six, tmp_path, cache, domain, *extra, "--loss-timeout", "20", timeout=300)
    assert code == 0, text[-3000:]
    assert_identical_valid(six, [tmp_path / "left.trace.json", tmp_path / "right.trace.json"])
    grown = {a: stats(tmp_path, a) for a in ("left", "right")}
    for a, doc in grown.items():
        g = doc["growth"]
        assert "growing 100 at a time" in (tmp_path / f"agent_{a}.log").read_text()
        assert g["switches"] > 0 and g["abandoned"] == 0 and g["failed_jobs"] == 0, g
        assert g["jobs"] >= g["builds"] > 0 and doc["stats"]["divergences"] == 0
    keys = ("switches", "switch_times", "nothing_new", "added", "candidates")  # alike: functions of the common history
    assert {k: grown["left"]["growth"][k] for k in keys} == {k: grown["right"]["growth"][k] for k in keys}


def test_two_arm_scenario_faster_than_real_time(tmp_path: Path, cache: Path, domain: int) -> None:
    # twice real time, D = 1 s of plan time (0.5 s of wall time): the slowest dispatcher call after
    # start() is some 40 ms of CPU on this plan, and a claim must reach every peer before its time
    t0 = time.monotonic()
    extra = ("--rate", "2", "--settle-ms", "1000", "--loss-timeout", "20", "--heartbeat", "1")
    code, _, text = launch(TWO_ARM, tmp_path, cache, domain, *extra, "--seed", "1254", timeout=400)
    assert code == 0, text[-3000:]
    events = assert_identical_valid(TWO_ARM, [tmp_path / "left.trace.json", tmp_path / "right.trace.json"])
    span = max(t for t, _ in events.values())
    assert time.monotonic() - t0 < span + 30  # startup (compiling into the cache) included
    for a in ("left", "right"):
        st = stats(tmp_path, a)
        assert st["stats"]["divergences"] == 0
        print(f"{a}: late claims {st['stats']['late_claims']}, slowest dispatcher call {st['calls']['max_wall_s']:.3f} s")


def test_three_agents(tmp_path: Path, cache: Path, domain: int) -> None:
    code, _, text = launch(THREE, tmp_path, cache, domain, *THREE_RUN)
    assert code == 0, text[-3000:]
    events = assert_identical_valid(THREE, [tmp_path / f"{a}.trace.json" for a in ("a", "b", "c")])
    assert events["survey.start"][1] == "c"


def test_sigkill_after_an_activity_survivors_complete(tmp_path: Path, cache: Path, domain: int) -> None:
    # 1.5 s: right after the SIGKILL the /clock publish can block for 1-3 s (Fast DDS); sim time
    # then pauses (chaski clock), where a jump made the survivors claim each other lost
    extra = (*THREE_RUN, "--loss-timeout", "1.5", "--lose", "c@survey.end")
    code, _, text = launch(THREE, tmp_path, cache, domain, *extra)
    assert code == 0, text[-3000:]
    assert "SIGKILL c after survey.end" in text
    assert not (tmp_path / "c.trace.json").exists()  # killed: no chance to write
    events = assert_identical_valid(THREE, [tmp_path / "a.trace.json", tmp_path / "b.trace.json"])
    assert events["survey.end"][1] == "c"


def test_restarted_after_loss_recovers_history_as_observer(tmp_path: Path, cache: Path, domain: int) -> None:
    # restarted 2 s of plan time after its kill, after the loss claim (about 1.2 s after it). At
    # half speed the new process's 2.6-3.6 s (wall) of start-up on the loaded 2-core machine is
    # 1.3-1.8 s of plan time, so it joins some 3 s before the plan's end; at full speed it came up
    # after the end (CI, 2026-12-19): that path is the test after this one
    extra = ["--rate", "0.5", "--settle-ms", "400", "--loss-timeout", "1.0", "--lose", "c@survey.end", "--restart", "c@2.0"]
    code, _, text = launch(THREE, tmp_path, cache, domain, *extra)
    assert code == 0, text[-3000:]
    log = restarted_c_observed(tmp_path)
    assert "declared lost at" in log and "observing" in log and "history recovered, 10 events" in log


def test_a_growing_agent_restarted_into_its_running_team_observes_and_says_why(tmp_path: Path, cache: Path, domain: int) -> None:
    # back 1 s of plan time after its kill, long before the 6 s loss timeout: not declared lost, it
    # would resume, but which table its growing team is on is not in the history it recovers
    extra = [*("--candidates", "8", "--grow", "4", "--rate", "0.5", "--settle-ms", "400", "--loss-timeout", "6")]
    code, _, text = launch(THREE, tmp_path, cache, domain, *extra, "--lose", "c@survey.end", "--restart", "c@1.0")
    assert code == 0, text[-3000:]
    log = restarted_c_observed(tmp_path)
    assert "a growing dispatcher cannot resume into a running team" in log and "Traceback" not in log
    assert "history recovered, 10 events" in log


def test_restarted_after_the_team_finished_recovers_the_whole_history(tmp_path: Path, cache: Path, domain: int) -> None:
    # restarted 20 s after its kill, some 10 s after the plan's end: the others stayed up for it
    # (--stay-up, set by the launch), so it hears their kept history and observes the finished run
    extra = [*THREE_RUN, "--loss-timeout", "1.0", "--lose", "c@survey.end", "--restart", "c@20"]
    code, _, text = launch(THREE, tmp_path, cache, domain, *extra)
    assert code == 0, text[-3000:]
    log = restarted_c_observed(tmp_path)
    assert load_trace(tmp_path / "a.trace.json").events["survey.end"][1] == "c"  # one of the identical traces
    # it hears the loss claim naming it, or the peers' done, first: either way it observes
    assert "the team's run is over" in log or "declared lost at" in log, log[-2000:]
    assert "history recovered, 10 events" in log
    for a in ("a", "b"):  # their runs ended long before the restart
        assert "plan completed: 10 events" in (tmp_path / f"agent_{a}.log").read_text()


def test_restarted_before_loss_resumes_dispatching(tmp_path: Path, cache: Path, domain: int) -> None:
    # c is killed right after its survey (its robot idle) and restarted a second later, long before
    # the loss timeout; only c can inspect, at 12 s or later: the plan completes only if c resumes
    extra = [*THREE_RUN, "--loss-timeout", "15", "--lose", "c@survey.end", "--restart", "c@1.0"]
    code, _, text = launch(THREE_RESUME, tmp_path, cache, domain, *extra)
    assert code == 0, text[-3000:]
    traces = [tmp_path / "a.trace.json", tmp_path / "b.trace.json", tmp_path / "c.restart.trace.json"]
    events = assert_identical_valid(THREE_RESUME, traces)
    doc = stats(tmp_path, "c.restart")
    assert doc["role"] == "dispatcher" and doc["completed"], doc.get("reason")
    log = (tmp_path / "agent_c.restart.log").read_text()
    m = re.search(r"resumed as a dispatcher at plan time (-?[0-9.]+)", log)
    assert m, log[-2000:]
    after = [e for e, (t, who) in events.items() if who == "c" and t > float(m.group(1))]
    assert "inspect.start" in after and "inspect.end" in after
    assert events["survey.end"][0] < float(m.group(1))
    for name in ("a", "b", "c.restart"):
        st = stats(tmp_path, name)["stats"]
        assert st["divergences"] == 0 and st["late_claims"] == 0, (name, st)


def test_restarted_mid_activity_re_attaches_to_its_robots_goal(tmp_path: Path, cache: Path, domain: int) -> None:
    # c is killed while its robot surveys (12-16 s; the goal went out 0.4 s before the kill, with
    # fetch2's start) and restarted at once, long before the loss timeout: only c can survey, so
    # the plan completes only if the restarted c takes its robot's running goal over
    extra = [*THREE_RUN, "--loss-timeout", "15", "--lose", "c@fetch2.start", "--restart", "c@0.5"]
    code, _, text = launch(LONG_SURVEY, tmp_path, cache, domain, *extra)
    assert code == 0, text[-3000:]
    traces = [tmp_path / "a.trace.json", tmp_path / "b.trace.json", tmp_path / "c.restart.trace.json"]
    events = assert_identical_valid(LONG_SURVEY, traces)
    doc = stats(tmp_path, "c.restart")
    assert doc["role"] == "dispatcher" and doc["completed"], doc.get("reason")
    log = (tmp_path / "agent_c.restart.log").read_text()
    m = re.search(r"resumed as a dispatcher at plan time (-?[0-9.]+).*re-attaching to its robot's goal survey", log)
    assert m, log[-2000:]
    assert events["survey.start"][0] < float(m.group(1)) < events["survey.end"][0]
    assert events["survey.end"][1] == "c"
    robot = (tmp_path / "robot_c.log").read_text()
    assert robot.count("goal survey: window") == 1 and "goal survey sent again: re-attached to the running job" in robot


@pytest.mark.parametrize("flag", ["--abort", "--hang"])
def test_robot_abort_or_no_answer_fails_with_the_reason(tmp_path: Path, cache: Path, domain: int, flag: str) -> None:
    # only c can survey, and the stack needs the survey: no candidate survives a failed survey
    t0 = time.monotonic()
    code, _, text = launch(THREE, tmp_path, cache, domain, *THREE_RUN, flag, "c@survey", timeout=120)
    assert code == 1, text[-3000:]
    assert time.monotonic() - t0 < 90
    c = stats(tmp_path, "c")
    assert not c["completed"]
    why = "fake robot told to abort survey" if flag == "--abort" else "no answer from the robot"
    assert why in c["robot"]["survey"] and "survey.end" in c["reason"]
    for a in ("a", "b"):
        assert not stats(tmp_path, a)["completed"]
    robot_log = (tmp_path / "robot_c.log").read_text()
    assert "canceled" in robot_log or flag == "--abort"  # the hung goal is cancelled by the agent


def _inject(domain: int, stop_after: float, plan: Path) -> dict[str, int]:
    """Publish bad messages of every kind on every topic of the team for ``stop_after`` seconds."""
    import rclpy
    from rclpy.context import Context

    from chaski_msgs_py.msg import AgentStatus, Claim, Execution, Heartbeat, LossClaim, Ready
    from chaski_ros import qos, topics
    from chaski_ros.convert import PROTOCOL_VERSION

    good = plan_hash(load_plan(plan))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, args=[])
    node = rclpy.create_node("mallory", namespace="chaski", context=ctx)
    types = {
        topics.CLAIMS: Claim,
        topics.EXECUTIONS: Execution,
        topics.READY: Ready,
        topics.HEARTBEATS: Heartbeat,
        topics.LOSS_CLAIMS: LossClaim,
    }
    pubs = {n: node.create_publisher(t, n, qos.for_topic(n, 10)) for n, t in types.items()}
    status_pub = node.create_publisher(AgentStatus, topics.STATUS, qos.status())
    sent = dict.fromkeys(types, 0)

    def base(t: type[Any], sender: str) -> Any:
        m = t()
        m.protocol_version, m.plan_hash, m.sender, m.time = PROTOCOL_VERSION, good, sender, 1.0
        if t is Claim:
            m.seq, m.events, m.performers = 10_000, ["fetch1.start"], ["a"]
        if t is LossClaim:
            m.seq, m.lost = 10_001, "b"
        if t in (Execution, Ready):
            m.event = "fetch1.start"
        if t is Execution:
            m.agent = "a"
        return m

    def variants(t: type[Any], sender: str) -> list[Any]:
        # each in a real agent's name (an agent ignores its own name: its own publications come back)
        out = []
        for field, value in (
            ("protocol_version", 99),
            ("plan_hash", "sha256:foreign"),
            ("sender", "mallory"),
            ("time", math.nan),
        ):
            m = base(t, sender)
            setattr(m, field, value)
            out.append(m)
        if t is Claim:
            m = base(t, sender)
            m.performers = ["a", "b"]  # malformed: more performers than events
            out.append(m)
        if t in (Claim, Execution, Ready):
            m = base(t, sender)
            if t is Claim:
                m.events = ["no_such_event"]
            else:
                m.event = "no_such_event"
            out.append(m)
        return out

    end = time.monotonic() + stop_after
    try:
        while time.monotonic() < end:
            time.sleep(0.5)
            for name, pub in pubs.items():
                if pub.get_subscription_count() == 0:
                    continue
                for sender in ("a", "b", "c"):
                    for m in variants(types[name], sender):
                        pub.publish(m)
                        sent[name] += 1
            st = AgentStatus()
            st.protocol_version, st.plan_hash, st.sender, st.state = PROTOCOL_VERSION, "sha256:foreign", "mallory", "done"
            status_pub.publish(st)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return sent


def test_bad_input_on_every_topic_is_dropped_counted_and_logged_once(tmp_path: Path, cache: Path, domain: int) -> None:
    import threading

    argv = [sys.executable, "-m", "chaski_ros.launch", str(THREE), "--out", str(tmp_path), "--cache-dir", str(cache)]
    argv += ["--domain", str(domain), "--quiet", *THREE_RUN]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sent: dict[str, int] = {}
    inj = threading.Thread(target=lambda: sent.update(_inject(domain, 14.0, THREE)))
    inj.start()
    try:
        text, _ = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=20)
        inj.join(timeout=30)
    assert proc.returncode == 0, text[-3000:]
    assert all(n > 0 for n in sent.values()), sent  # every topic was matched and hit
    assert_identical_valid(THREE, [tmp_path / f"{a}.trace.json" for a in ("a", "b", "c")])
    for a in ("a", "b", "c"):
        doc = stats(tmp_path, a)
        assert all(doc["dropped"][k] > 0 for k in ("malformed", "foreign_hash", "unknown_sender", "bad_time", "unknown_event")), (
            a,
            doc["dropped"],
        )
        assert doc["stats"]["divergences"] == 0
        log = (tmp_path / f"agent_{a}.log").read_text()
        for kind in ("malformed", "foreign_hash", "unknown_sender", "bad_time", "unknown_event"):
            assert log.count(f"dropping {kind} input") == 1, (a, kind)
        assert "Traceback" not in log


def _pid_of(domain: int, module: str, timeout: float) -> int:
    """The pid of this domain's ``python -m <module>`` child (ours: the domain is held by our lock)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for pid in os.listdir("/proc"):
            if not pid.isdigit():
                continue
            try:
                env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if f"ROS_DOMAIN_ID={domain}".encode() in env and module.encode() in cmd:
                return int(pid)
        time.sleep(0.1)
    pytest.fail(f"no {module} process on domain {domain} after {timeout} s")


def test_a_stalled_clock_pauses_the_team_and_no_live_agent_is_claimed_lost(tmp_path: Path, cache: Path, domain: int) -> None:
    """The /clock process held for 2.5 s (as a Fast DDS publish held it for 1 s, then 2 s, right
    after a subscriber was SIGKILLed): sim time pauses and every agent goes on. Were sim time to
    jump 2.5 s at the end of the stall, every agent would see every peer silent for longer than the
    1.5 s loss timeout at once, and the three live agents would claim each other lost."""
    argv = [sys.executable, "-m", "chaski_ros.launch", str(THREE), "--out", str(tmp_path), "--cache-dir", str(cache)]
    argv += ["--domain", str(domain), "--quiet", *THREE_RUN, "--loss-timeout", "1.5"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    stalled = False
    try:
        clock = _pid_of(domain, "chaski_ros.clock", 60)
        log = tmp_path / "agent_a.log"
        end = time.monotonic() + 120
        while time.monotonic() < end and not (log.is_file() and "executed fetch2.start" in log.read_text()):
            time.sleep(0.05)  # dispatching, every robot busy
        os.kill(clock, signal.SIGSTOP)
        stalled = True
        time.sleep(2.5)
        os.kill(clock, signal.SIGCONT)
        stalled = False
        text, _ = proc.communicate(timeout=180)
    finally:
        if stalled:
            os.kill(clock, signal.SIGCONT)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=20)
    assert proc.returncode == 0, text[-3000:]
    assert_identical_valid(THREE, [tmp_path / f"{a}.trace.json" for a in ("a", "b", "c")])
    assert "sim time paused, not jumped" in (tmp_path / "clock.log").read_text()
    for a in ("a", "b", "c"):
        assert "lost" not in (tmp_path / f"agent_{a}.log").read_text(), a


def test_an_epoch_never_claimed_ends_the_run_with_the_reason_not_a_hang(tmp_path: Path, cache: Path, domain: int) -> None:
    """The run at rate 4 that never ended: the epoch's claim is due D before it, and a wake-up that
    came too late (its timer counted from before the call that set it, since fixed) left it
    unclaimable while both agents heartbeat on, with nothing to end the run.
    Injected here deterministically: a start lead under D puts the epoch's claim time in the past
    before the agents dispatch. Each agent must fail, the dispatcher saying the epoch's claim time
    went by (or else the watchdog at plan time D + loss timeout, 2.5 s here), and the launch with
    them; with neither it ran until the launch's timeout."""
    t0 = time.monotonic()
    extra = ("--settle-ms", "500", "--start-lead", "0.1", "--loss-timeout", "2")
    code, summary, text = launch(FIG2, tmp_path, cache, domain, *extra, timeout=240)
    assert code == 1, text[-3000:]
    assert time.monotonic() - t0 < 90, "ended, but by the launch's timeout rather than the agents' watchdog"
    assert not any("timeout" in r for r in summary["reasons"]), summary["reasons"]
    for a in ("left", "right"):
        doc = stats(tmp_path, a)
        assert not doc["completed"] and doc["events"] == {}
        # the dispatcher itself fails a run whose epoch's claim time went by; the watchdog is the net
        reason = doc["reason"]
        assert "the epoch s was not claimed in time" in reason or "watchdog: the epoch 's' was not executed" in reason, reason
        assert "Traceback" not in (tmp_path / f"agent_{a}.log").read_text()


def test_two_agents_stalled_together_go_on_as_one_team() -> None:
    """Both agent processes SIGSTOPped past the loss timeout (bench/mutual_loss.py), over real DDS:
    each claims the other lost. The first claim stands at both, the other agent observes the rest,
    and the traces agree (before the rule, both finished alone and did a3 twice). Where they resume
    a few ms apart, the one that resumed first may have claimed a3 before the other's claim that
    it is lost came: then that claim is void (``refuting_execution``; before, it stranded a3 and
    the plan failed, CI 2026-12-20) and both finish as dispatchers."""
    import argparse
    import importlib.util

    spec = importlib.util.spec_from_file_location("mutual_loss", ROOT / "bench" / "mutual_loss.py")
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    run = bench.one_run(argparse.Namespace(stall=3.0, loss_timeout=1.0, settle_ms=200.0), 0)
    assert run["launch_exit"] == 0, run
    assert run["histories_agree"], run
    reasons = {a: v["reason"] for a, v in run["agents"].items()}
    gone = [a for a, why in reasons.items() if why and why.startswith("observer: declared lost by")]
    assert all(v["completed"] for v in run["agents"].values()), reasons
    if gone:
        assert len(gone) == 1, reasons
        (survivor,) = set(reasons) - set(gone)
        assert run["agents"][survivor]["events"]["a3.start"][1] == survivor
    else:
        assert not any(reasons.values()), reasons  # both dispatched to the end
