"""The agent node's parameters: their declarations with descriptors, and the ``chaski agent``
command line that sets them (``--ros-args --params-file`` works as well)."""

from __future__ import annotations

import argparse

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter

from . import topics
from .cache import default_cache_dir

__all__ = ["declare", "parser", "overrides"]

_S, _D, _B = ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_BOOL
_I = ParameterType.PARAMETER_INTEGER


def _desc(text: str, kind: int, read_only: bool = False) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, type=kind, read_only=read_only)


def declare(node: Node, node_name: str, namespace: str) -> None:
    """Declare every parameter of the agent node (``use_sim_time`` is rclpy's own)."""
    node.declare_parameter("name", node_name, _desc("agent name (one of the plan's agents)", _S))
    node.declare_parameter("plan", "", _desc("chaski-plan/1 file", _S))
    node.declare_parameter("compiled", "", _desc("chaski-compiled/1 file (empty: cache or compile)", _S))
    node.declare_parameter("cache_dir", str(default_cache_dir()), _desc("compiled plans cached by plan hash", _S))
    node.declare_parameter(
        "candidates",
        0,
        _desc("0: every component (the compiled trie); N: N drawn from the decision diagram, the same N for the team", _I),
    )
    node.declare_parameter(
        "grow",
        0,
        _desc("0: no growth; M: with candidates, M more drawn after each execution instant, every agent alike", _I),
    )
    node.declare_parameter(
        "grow_lead", 2.0, _desc("from a growth point to the switch onto the grown table (the build's time), s of plan time", _D)
    )
    node.declare_parameter("grow_seed", 0, _desc("seeds the draws after each instant (the same for the team)", _I))
    node.declare_parameter(
        "grow_witnesses",
        False,
        _desc(
            "also grow with a witness of each pending event's exact earliest and latest the draws miss (alike for the team)", _B
        ),
    )
    node.declare_parameter("settle", 0.05, _desc("claim settle interval D, seconds of plan time", _D))
    node.declare_parameter("heartbeat", 0.5, _desc("heartbeat period, seconds", _D))
    node.declare_parameter("loss_timeout", 2.0, _desc("a peer silent this long is claimed lost, seconds", _D))
    node.declare_parameter("join_timeout", 30.0, _desc("start without agents still missing after this, seconds", _D))
    node.declare_parameter("start_lead", 0.0, _desc("epoch = max(ready stamps) + this (0: max(1, 4 settle))", _D))
    node.declare_parameter("trace", "", _desc("write the history here as chaski-trace/1 at the end", _S))
    node.declare_parameter("autostart", True, _desc("walk the node to active at start", _B))
    node.declare_parameter("exit_when_done", True, _desc("shut the process down once the plan is over", _B))
    node.declare_parameter("namespace", namespace, _desc("the team's namespace", _S, read_only=True))


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="chaski agent", description="run one agent of a plan as a managed ROS 2 node")
    ap.add_argument("--name", help="agent name (default: the 'name' parameter)")
    ap.add_argument("--plan", help="chaski-plan/1 file")
    ap.add_argument("--compiled", help="chaski-compiled/1 file (default: cache by plan hash, or compile)")
    ap.add_argument("--cache-dir", help="where compiled plans are cached")
    ap.add_argument("--candidates", type=int, help="dispatch on N components drawn from the decision diagram (default 0: all)")
    ap.add_argument("--grow", type=int, help="with --candidates: draw M more after each execution instant (default 0: none)")
    ap.add_argument("--grow-lead", type=float, help="from a growth point to the switch, s of plan time (default 2)")
    ap.add_argument("--grow-seed", type=int, help="seeds the draws after each instant (default 0; alike for the team)")
    ap.add_argument("--grow-witnesses", action="store_true", help="also grow with the window witnesses the draws miss")
    ap.add_argument("--settle-ms", type=float, help="claim settle interval D in ms of plan time")
    ap.add_argument("--heartbeat", type=float, help="heartbeat period, s")
    ap.add_argument("--loss-timeout", type=float, help="loss timeout, s")
    ap.add_argument("--join-timeout", type=float, help="join timeout, s (wall)")
    ap.add_argument("--start-lead", type=float, help="epoch = max(ready stamps) + this, s (default max(1, 4 D))")
    ap.add_argument("--trace", help="write the history here (chaski-trace/1)")
    ap.add_argument("--namespace", default=topics.DEFAULT_NAMESPACE, help="the team's namespace (default chaski)")
    ap.add_argument("--use-sim-time", action="store_true", help="follow /clock")
    ap.add_argument("--no-autostart", action="store_true", help="stay unconfigured until told by lifecycle services")
    ap.add_argument(
        "--stay-up",
        action="store_true",
        help="keep the process up once the plan is over (serving the history to late joiners) until stopped; "
        "stop it before another run of the plan on the same domain and namespace, which would adopt its epoch",
    )
    return ap


def overrides(args: argparse.Namespace) -> list[Parameter]:
    """The parameters the command line sets (those it leaves out keep their declared defaults)."""
    out: list[Parameter] = []
    for key, val in (
        ("name", args.name),
        ("plan", args.plan),
        ("compiled", args.compiled),
        ("cache_dir", args.cache_dir),
        ("candidates", args.candidates),
        ("grow", args.grow),
        ("grow_lead", args.grow_lead),
        ("grow_seed", args.grow_seed),
        ("settle", None if args.settle_ms is None else args.settle_ms / 1000.0),
        ("heartbeat", args.heartbeat),
        ("loss_timeout", args.loss_timeout),
        ("join_timeout", args.join_timeout),
        ("start_lead", args.start_lead),
        ("trace", args.trace),
    ):
        if val is not None:
            out.append(Parameter(key, value=val))
    if args.grow_witnesses:
        out.append(Parameter("grow_witnesses", value=True))
    if args.use_sim_time:
        out.append(Parameter("use_sim_time", value=True))
    if args.no_autostart:
        out.append(Parameter("autostart", value=False))
    if args.stay_up:
        out.append(Parameter("exit_when_done", value=False))
    return out
