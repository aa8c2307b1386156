"""``chaski launch PLAN``: one OS process per agent plus the robot side, on an isolated ROS domain.

Children: with ``--rate R`` a clock process publishing /clock R times faster than real time (every
node then uses sim time); one fake robot per agent (``--robot fake``) or the simulator
(``--robot sim``, which owns /clock); one agent process per agent of the plan. All share
``ROS_DOMAIN_ID`` (a free one by default, held by a lock file) and localhost discovery.
``--lose A@E`` SIGKILLs agent A right after event E executes (as seen on the executions topic);
``--restart A@S`` starts it again S seconds of plan time after it was killed; the other agents
then stay up once their run is over (``--stay-up``), keeping the team's history for the restarted
one however late it comes, until it is over too. The traces are
collected into DIR (``<agent>.trace.json``; a restarted agent's as ``<agent>.restart.trace.json``),
one timeline is printed, and the exit code is 0 only if the plan completed and every surviving
agent's trace is identical and valid (``chaski_core.trace.check_trace``). Ctrl-C stops every child.
No run waits forever: every agent fails by its watchdog (``watchdog``) once the plan's horizon plus a
margin has passed in plan time, and the launch gives up (``timeout`` in its reasons) after the
join's allowance plus twice that limit in wall time at the rate.
"""

from __future__ import annotations

import argparse
import contextlib
import faulthandler
import fcntl
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, NoReturn

from chaski_core.errors import ChaskiError
from chaski_core.plan import Plan, load_plan
from chaski_core.trace import check_trace, load_trace

from . import topics
from .cache import cached_path, default_cache_dir, table_for
from .watchdog import Watchdog

__all__ = ["main", "claim_domain", "LaunchResult", "verdict"]

_PY = [sys.executable, "-m"]
#: wall seconds an agent may take to exit once every agent's trace is written (normally about 1-2)
EXIT_GRACE = 15.0


def claim_domain(first: int = 100, last: int = 232) -> tuple[int, IO[str]]:
    """A ROS domain no other ``chaski launch`` on this machine holds (a lock file per domain)."""
    ids = list(range(first, last + 1))
    random.Random(os.getpid()).shuffle(ids)
    for d in ids:
        f = open(Path(tempfile.gettempdir()) / f"chaski-ros-domain-{d}.lock", "w")  # noqa: SIM115 - held until exit
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return d, f
        except OSError:
            f.close()
    raise ChaskiError(f"no free ROS domain in {first}-{last}")


@dataclass
class _Child:
    name: str
    argv: list[str]
    log: Path
    proc: subprocess.Popen[bytes] | None = None
    killed: bool = False

    def start(self, env: dict[str, str]) -> None:
        with open(self.log, "ab") as out:
            self.proc = subprocess.Popen(self.argv, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def signal(self, sig: int) -> None:
        if self.alive():
            assert self.proc is not None
            self.proc.send_signal(sig)


@dataclass
class LaunchResult:
    ok: bool
    reasons: list[str]
    traces: dict[str, dict[str, Any]] = field(default_factory=dict)


def _spec(text: str | None, sep: str, what: str, plan: Plan) -> tuple[str, str] | None:
    if text is None:
        return None
    agent, s, rest = text.partition(sep)
    if not s or agent not in plan.agents or not rest:
        raise ChaskiError(f"{what} {text!r}: need AGENT{sep}... with an agent of {list(plan.agents)}")
    return agent, rest


def verdict(plan: Plan, trace_files: dict[str, Path]) -> LaunchResult:
    """Completed, identical and valid: the launch's exit condition over the surviving agents' traces."""
    reasons: list[str] = []
    docs: dict[str, dict[str, Any]] = {}
    events: dict[str, Any] = {}
    for who, path in trace_files.items():
        if not path.is_file():
            reasons.append(f"{who}: no trace written ({path})")
            continue
        doc = json.loads(path.read_text())
        docs[who] = doc
        if not doc.get("completed"):
            reasons.append(f"{who}: the plan did not complete ({doc.get('reason')})")
        tr = load_trace(path)
        events[who] = dict(tr.events)
        problems = check_trace(plan, tr)
        if problems:
            reasons.append(f"{who}: invalid trace: {'; '.join(problems[:3])}")
    ref = next(iter(events.values()), None)
    for who, ev in events.items():
        if ev != ref:
            reasons.append(f"{who}: trace differs from {next(iter(events))}'s")
    if not trace_files:
        reasons.append("no surviving agent")
    return LaunchResult(not reasons, reasons, docs)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="chaski launch", description="run a plan with one ROS 2 process per agent")
    ap.add_argument("plan")
    ap.add_argument("--robot", choices=["fake", "sim"], default="fake")
    ap.add_argument("--rate", type=float, help="run R times faster than real time (a /clock process; sim time)")
    ap.add_argument("--settle-ms", type=float, default=200.0, help="claim settle interval D, ms of plan time (default 200)")
    ap.add_argument("--heartbeat", type=float, default=0.5)
    ap.add_argument("--loss-timeout", type=float, default=2.0)
    ap.add_argument("--start-lead", type=float, help="the agents' epoch = max(ready stamps) + this, s (default max(1, 4 D))")
    ap.add_argument("--lose", metavar="AGENT@EVENT", help="SIGKILL AGENT right after EVENT executes")
    ap.add_argument("--restart", metavar="AGENT@SECONDS", help="start AGENT again SECONDS of plan time after it was killed")
    ap.add_argument("--slow", action="append", default=[], metavar="AGENT=FACTOR", help="stretch AGENT's robot durations")
    ap.add_argument("--abort", action="append", default=[], metavar="AGENT@ACTIVITY", help="AGENT's fake robot aborts ACTIVITY")
    ap.add_argument("--hang", action="append", default=[], metavar="AGENT@ACTIVITY", help="AGENT's fake robot never answers")
    ap.add_argument("--seed", type=int, default=0, help="seeds the fake robots")
    ap.add_argument("--domain", type=int, help="ROS_DOMAIN_ID (default: a free one)")
    ap.add_argument("--namespace", default=topics.DEFAULT_NAMESPACE)
    ap.add_argument("--out", default="out/launch", help="traces and logs go here (default out/launch)")
    ap.add_argument("--cache-dir", help="compiled plans cached by plan hash here")
    ap.add_argument(
        "--candidates",
        type=int,
        default=0,
        metavar="N",
        help="every agent dispatches on N components drawn from the decision diagram (plans too large to compile)",
    )
    ap.add_argument(
        "--grow",
        type=int,
        default=0,
        metavar="M",
        help="with --candidates: every agent draws M more after each execution instant and switches to the grown table",
    )
    ap.add_argument("--grow-lead", type=float, help="from a growth point to the switch, s of plan time (default 2)")
    ap.add_argument("--timeout", type=float, help="give up after this many wall seconds (default: from the plan)")
    ap.add_argument("--quiet", action="store_true", help="no live timeline")
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    try:
        code = _run(args)
    except ChaskiError as exc:
        print(f"chaski launch: {exc}", file=sys.stderr)
        code = 2
    except Exception:  # a bug: said in full, and the exit still skips the middleware's teardown
        traceback.print_exc()
        code = 3
    _leave(code)


def _run(args: argparse.Namespace) -> int:
    plan = load_plan(args.plan)
    if args.grow and not args.candidates:
        raise ChaskiError("--grow tops up drawn candidates: give --candidates N too")
    lose = _spec(args.lose, "@", "--lose", plan)
    if lose and lose[1] not in plan.index:
        raise ChaskiError(f"--lose {args.lose!r}: {lose[1]!r} is not one of the plan's events")
    restart = _spec(args.restart, "@", "--restart", plan)
    if restart and (lose is None or restart[0] != lose[0]):
        raise ChaskiError("--restart needs --lose of the same agent")
    slow = dict(_spec(s, "=", "--slow", plan) or ("", "") for s in args.slow)
    rate = args.rate or 1.0
    sim_time = args.rate is not None or args.robot == "sim"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for old in [*out.glob("*.trace.json"), *out.glob("*.log")]:
        old.unlink()
    cache = Path(args.cache_dir) if args.cache_dir else default_cache_dir()
    t0 = time.monotonic()
    _, source = table_for(plan, cache, candidates=args.candidates)
    compiled = cached_path(plan, cache)
    print(f"chaski launch: plan {plan.name!r}, compiled form from {source} in {time.monotonic() - t0:.1f} s", file=sys.stderr)
    lock = None
    if args.domain is None:
        domain, lock = claim_domain()
    else:
        domain = args.domain
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    os.environ.update({"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    ns = args.namespace.strip("/")
    sim_flag = ["--use-sim-time"] if sim_time else []

    def agent_child(a: str, suffix: str = "") -> _Child:
        argv = [*_PY, "chaski_ros.agent", "--name", a, "--plan", args.plan, "--namespace", ns, "--cache-dir", str(cache)]
        argv += ["--candidates", str(args.candidates)] if args.candidates else ["--compiled", str(compiled)]
        if args.grow:
            argv += ["--grow", str(args.grow), *(["--grow-lead", str(args.grow_lead)] if args.grow_lead is not None else [])]
        argv += ["--settle-ms", str(args.settle_ms), "--heartbeat", str(args.heartbeat), "--loss-timeout", str(args.loss_timeout)]
        argv += ["--trace", str(out / f"{a}{suffix}.trace.json"), *sim_flag]
        if args.start_lead is not None:
            argv += ["--start-lead", str(args.start_lead)]
        if restart and not suffix:
            argv += ["--stay-up"]
        return _Child(f"{a}{suffix}", argv, out / f"agent_{a}{suffix}.log")

    side: list[_Child] = []
    if args.robot == "sim":
        argv = [str(Path(sys.executable).parent / "chaski"), "sim", "--plan", args.plan, "--rate", str(rate), "--out", str(out)]
        for a, f in slow.items():
            argv += ["--slow", f"{a}={f}"]
        side.append(_Child("sim", argv, out / "sim.log"))
    else:
        if args.rate is not None:
            side.append(_Child("clock", [*_PY, "chaski_ros.clock", "--rate", str(rate)], out / "clock.log"))
        for a in plan.agents:
            argv = [*_PY, "chaski_ros.robot", "--fake", "--agent", a, "--namespace", ns, "--seed", str(args.seed), *sim_flag]
            argv += ["--slow", slow.get(a, "1")]
            for flag, items in (("--abort", args.abort), ("--hang", args.hang)):
                for item in items:
                    who, act = _spec(item, "@", flag, plan) or ("", "")
                    if who == a:
                        argv += [flag, act]
            side.append(_Child(f"robot_{a}", argv, out / f"robot_{a}.log"))
    agents = {a: agent_child(a) for a in plan.agents}
    # the agents end by the watchdog's limit in plan time; the launch allows the join and the
    # start-up (wall) plus twice that limit at the rate (a stalled clock pauses plan time)
    limit = Watchdog.of(plan, args.settle_ms / 1000.0, args.loss_timeout).over_by
    timeout = args.timeout or (60.0 + 2 * limit / rate)

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from .monitor import TeamWatcher

    stop: list[int] = []
    old_int = signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    old_term = signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    rclpy.init(args=["chaski_launch"], signal_handler_options=SignalHandlerOptions.NO)
    killed_at: float | None = None
    restarted: _Child | None = None
    seen: list[str] = []
    watcher = None
    try:
        watcher = TeamWatcher(ns, None if args.quiet else sys.stdout, lambda e, t, a: seen.append(e))
        for c in [*side, *agents.values()]:
            c.start(env)
        start = time.monotonic()
        # should anything below hang past the run's own timeout, every thread's stack is said
        faulthandler.dump_traceback_later(timeout + 30.0, file=sys.stderr)
        ended_at: float | None = None  # when every agent had written its trace (its run over)
        lingered: list[str] = []
        while not stop and time.monotonic() - start < timeout:
            rclpy.spin_once(watcher, timeout_sec=0.02)
            if lose and killed_at is None and lose[1] in seen:
                agents[lose[0]].signal(signal.SIGKILL)
                agents[lose[0]].killed = True
                killed_at = time.monotonic()
                print(f"chaski launch: SIGKILL {lose[0]} after {lose[1]}", file=sys.stderr)
            if (
                restart
                and killed_at is not None
                and restarted is None
                and time.monotonic() - killed_at >= float(restart[1]) / rate
            ):
                restarted = agent_child(restart[0], ".restart")
                restarted.start(env)
                print(f"chaski launch: restarted {restart[0]}", file=sys.stderr)
            running = [c for c in agents.values() if c.alive()] + ([restarted] if restarted and restarted.alive() else [])
            if not running and (restart is None or killed_at is None or restarted is not None):
                break
            # with a restart the others stay up for the restarted agent once their runs are over:
            # done when it is over too, or at once if the loss that would restart it never came
            traced = {a: (out / f"{a}.trace.json").is_file() for a, c in agents.items() if not c.killed}
            others_over = all(traced[a] or not agents[a].alive() for a in traced)
            restart_over = (restarted is None and killed_at is None) or (restarted is not None and not restarted.alive())
            if restart and others_over and restart_over:
                break
            written = all(traced.values())
            if restart and killed_at is not None:
                written = written and restarted is not None and (out / f"{restarted.name}.trace.json").is_file()
            if written:
                # every run is over and its trace written: a process that does not exit soon after
                # (seen: stuck after "plan completed", in the middleware's teardown) is stopped
                # below, and said, not waited for; with a restart the others stay up by design
                ended_at = ended_at or time.monotonic()
                if time.monotonic() - ended_at > EXIT_GRACE:
                    expected = [restarted] if restart and restarted is not None else running
                    lingered = [c.name for c in expected if c.alive()]
                    break
            if any(not c.alive() for c in side) and args.robot == "fake":
                print("chaski launch: a robot or the clock exited early", file=sys.stderr)
                break
        timed_out = time.monotonic() - start >= timeout
        for c in [*agents.values(), *([restarted] if restarted else [])]:
            c.signal(signal.SIGINT)
        _wait([*agents.values(), *([restarted] if restarted else [])], 10.0)
        for c in side:
            c.signal(signal.SIGINT)
        side_codes = _wait(side, 30.0 if args.robot == "sim" else 5.0)
    finally:
        for c in [*side, *agents.values(), *([restarted] if restarted else [])]:
            c.signal(signal.SIGKILL)
        faulthandler.cancel_dump_traceback_later()
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)
        if lock is not None:
            lock.close()
    files = {a: out / f"{a}.trace.json" for a, c in agents.items() if not c.killed}
    if restarted is not None:
        files[restarted.name] = out / f"{restarted.name}.trace.json"
    result = verdict(plan, files)
    if stop:
        result.ok = False
        result.reasons.append("interrupted")
    if timed_out:
        result.ok = False
        result.reasons.append(f"timeout: not over after {timeout:.0f} s")
    if lingered:
        print(
            f"chaski launch: {', '.join(lingered)} had not exited {EXIT_GRACE:g} s after writing its trace: stopped",
            file=sys.stderr,
        )
    if args.robot == "sim" and side_codes.get("sim") != 0:
        result.ok = False
        result.reasons.append(f"the simulator exited {side_codes.get('sim')} (world check failed or it crashed)")
    summary = {
        "ok": result.ok,
        "reasons": result.reasons,
        "stopped_after_their_run": lingered,
        "domain": domain,
        "out": str(out),
        "agents": {
            w: {k: d.get(k) for k in ("role", "completed", "reason", "stats", "dropped")} for w, d in result.traces.items()
        },
    }
    (out / "launch.json").write_text(json.dumps(summary, indent=1))
    print("timeline:")
    for t, a, e in watcher.timeline() if watcher else []:
        print(f"  {t:10.3f}  {a:>10}  {e}")
    print(("OK: " if result.ok else "FAILED: ") + ("; ".join(result.reasons) or f"{len(files)} identical valid traces in {out}"))
    return 0 if result.ok else 1


def _leave(code: int) -> NoReturn:
    """End the process once the verdict is out, leaving the launch's own ROS teardown to the exit.

    The launch's watcher node is not destroyed, nor rclpy shut down: twice (2026-12-19 and a CI
    run of 2026-12-20, every trace written and valid) destroying it hung inside Fast DDS's
    deletion of a writer, in C++ that holds the GIL, so no Python-level time limit (a thread
    given a deadline, a signal handler) could run, and the verdict never came. The exit frees
    the middleware's resources, as it does for an agent killed by a signal.
    """
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe: nothing more can be said
            stream.flush()
    os._exit(code)


def _wait(children: list[_Child], limit: float) -> dict[str, int | None]:
    end = time.monotonic() + limit
    codes: dict[str, int | None] = {}
    for c in children:
        if c.proc is None:
            continue
        try:
            codes[c.name] = c.proc.wait(timeout=max(0.1, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            c.signal(signal.SIGKILL)
            codes[c.name] = None
    return codes


if __name__ == "__main__":
    sys.exit(main())
