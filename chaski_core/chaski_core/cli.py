"""The ``chaski`` command line.

Exit codes: 0 success, 1 infeasible plan, 2 malformed input or usage error.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, TextIO

from .baseline import component_stns
from .compile import ica_map
from .errors import ChaskiError, InfeasiblePlanError, PlanError
from .plan import load_plan

__all__ = ["main"]

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT = 0, 1, 2


@contextmanager
def _progress(total: int, desc: str, stream: TextIO) -> Iterator[Callable[[int], None] | None]:
    """A progress bar on ``stream`` when it is a terminal; otherwise no callback at all."""
    if not stream.isatty() or total < 2:
        yield None
        return
    from tqdm import tqdm

    with tqdm(total=total, desc=desc, file=stream, unit="asg", leave=False, mininterval=0.2) as bar:

        def step(k: int) -> None:
            bar.update(k)

        yield step


def _cmd_compile(args: argparse.Namespace) -> int:
    plan = load_plan(args.plan)
    with _progress(plan.assignment_count(), "ICA-MAP", sys.stderr) as cb:
        compiled = ica_map(plan, progress=cb)
    with _progress(sum(len(a.options) for a in plan.activities[:1]) or 1, "component STNs", sys.stderr) as cb:
        baseline = component_stns(plan, progress=cb)
    if args.output:
        compiled.save(args.output)
    st = compiled.stats
    summary: dict[str, Any] = {
        "plan": plan.name,
        "agents": len(plan.agents),
        "activities": len(plan.activities),
        "events": len(plan.events),
        "assignments_total": st.assignments_total,
        "assignments_feasible": st.assignments_feasible,
        "components_feasible": st.components_feasible,
        "constraints_s": len(compiled.s),
        "constraints_compact": compiled.constraints_compact,
        "constraints_component_stn": baseline.constraints,
        "compile_seconds": round(st.seconds, 6),
        "component_stn_seconds": round(baseline.seconds, 6),
        "content_hash": compiled.content_hash,
    }
    if args.output:
        summary["output"] = args.output
    if args.json:
        print(json.dumps(summary))
    else:
        ratio = baseline.constraints / max(1, compiled.constraints_compact)
        print(f"plan {plan.name!r}: {len(plan.agents)} agents, {len(plan.activities)} activities, {len(plan.events)} events")
        print(f"  task assignments: {st.assignments_feasible} feasible of {st.assignments_total}")
        print(f"  component STNs (assignment + synchronization): {st.components_feasible} feasible")
        print(
            f"  constraints: compact {compiled.constraints_compact} (|S| = {len(compiled.s)}), "
            f"component STNs {baseline.constraints} ({ratio:.1f}x)"
        )
        print(f"  compile: ICA-MAP {st.seconds:.3f} s, component STNs {baseline.seconds:.3f} s")
        if args.output:
            print(f"  wrote {args.output} ({compiled.content_hash})")
    return EXIT_OK


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="chaski", description="Chaski: multi-agent plan executive (Shah, Conrad, Williams 2009)")
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compile", help="compile a plan with ICA-MAP and compare with the component-STN baseline")
    c.add_argument("plan", help="a chaski-plan/1 file (YAML or JSON)")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument("-o", "--output", help="write the compiled plan (chaski-compiled/1 JSON) here")
    c.set_defaults(func=_cmd_compile)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except PlanError as exc:
        if getattr(args, "json", False):
            print(json.dumps({"error": "malformed plan", "issues": [str(i) for i in exc.issues], "file": exc.source}))
        print(f"chaski: malformed plan\n{exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except InfeasiblePlanError as exc:
        extra: dict[str, Any] = {}
        if exc.cycle is not None:
            extra["cycle"] = exc.cycle.events
            extra["constraints"] = list(dict.fromkeys(exc.cycle.reasons))
        if getattr(args, "json", False):
            print(json.dumps({"feasible": False, "reason": exc.reason, **extra}))
        print(f"chaski: {exc}", file=sys.stderr)
        return EXIT_INFEASIBLE
    except ChaskiError as exc:
        print(f"chaski: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("chaski: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
