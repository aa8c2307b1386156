"""Gantt charts of an execution: a chaski-trace/1 trace drawn against its plan.

One row per agent; each activity is a bar from its start to its end; beside each bar, the windows
of its start and end events (capped lines above and below it, in the bar's colour); free events (the epoch, milestones)
as vertical lines; deadlines from the epoch as red lines; hand-overs (a give and a take, or two
activities of different agents whose starts are tied by a [0, 0] constraint) linked by a bracket.

An event's window is the one it had in the executed candidate: the plan's constraints, the
trace's task assignment and each agent's order of its activities (as the trace shows them), and
every event executed before it fixed at its time; the window is then the earliest and latest
time of the event in that simple temporal network.

    python -m chaski_core.gantt PLAN TRACE -o gantt.png
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .dispatch import TIME_EPS
from .errors import ChaskiError
from .plan import Plan, load_plan
from .stn import LabeledEdge, distance_matrix, floyd_warshall
from .trace import Trace, check_trace, load_trace

__all__ = ["event_windows", "hand_overs", "render_gantt", "main"]

_KIND_COLOURS = {
    "remove_ball": "#d9534f",
    "pick_striped": "#5b7fd6",
    "give": "#3a9d5d",
    "take": "#3a9d5d",
}
_PALETTE = ["#d9534f", "#5b7fd6", "#3a9d5d", "#e0a030", "#8e5bb5", "#3aa6b9", "#a0a0a0"]


def _edges(plan: Plan, trace: Trace) -> list[LabeledEdge]:
    """The executed candidate's network: constraints, assigned durations, each agent's order."""
    ix = plan.index
    e0 = ix[plan.epoch]
    edges: list[LabeledEdge] = []

    def add(u: str, v: str, lo: float, hi: float, why: str) -> None:
        if hi < math.inf:
            edges.append(LabeledEdge(ix[u], ix[v], hi, why))
        if lo > -math.inf:
            edges.append(LabeledEdge(ix[v], ix[u], -lo, why))

    for ev in plan.events:
        if ev != plan.epoch:
            edges.append(LabeledEdge(ix[ev], e0, 0.0, "after the epoch"))
    for c in plan.constraints:
        add(c.source, c.target, c.lo, c.hi, c.describe())
    order: dict[str, list[tuple[float, str]]] = {}
    for act in plan.activities:
        agent = trace.assignments.get(act.id)
        if agent is None or agent not in act.options:
            continue
        lo, hi = act.options[agent]
        add(act.start, act.end, lo, hi, f"{act.id} by {agent}")
        if act.start in trace.events:
            order.setdefault(agent, []).append((trace.events[act.start][0], act.id))
    for spans in order.values():
        spans.sort()
        for (_, x), (_, y) in itertools.pairwise(spans):
            add(plan.activity(x).end, plan.activity(y).start, 0.0, math.inf, f"{x} before {y}")
    return edges


def event_windows(plan: Plan, trace: Trace) -> dict[str, tuple[float, float]]:
    """For each executed event, [earliest, latest] given everything executed before it (see module doc)."""
    n = len(plan.events)
    e0 = plan.index[plan.epoch]
    base = distance_matrix(n, _edges(plan, trace))
    done = sorted(((t, ev) for ev, (t, _) in trace.events.items() if ev in plan.index), key=lambda x: x[0])
    windows: dict[str, tuple[float, float]] = {}
    for t, ev in done:
        d = base.copy()
        for t2, ev2 in done:
            if t2 < t - TIME_EPS:
                y = plan.index[ev2]
                d[e0, y] = min(d[e0, y], t2)
                d[y, e0] = min(d[y, e0], -t2)
        apsp = floyd_warshall(d)
        x = plan.index[ev]
        if np.any(np.diag(apsp) < -1e-6):
            continue  # the history before it is already inconsistent (an invalid trace): no window to show
        windows[ev] = (float(-apsp[x, e0]), float(apsp[e0, x]))
    return windows


def hand_overs(plan: Plan, trace: Trace) -> list[tuple[str, str]]:
    """Pairs of activities done together by different agents: give/take motions, or starts tied by [0, 0]."""
    pairs: list[tuple[str, str]] = []
    seen: set[frozenset[str]] = set()
    for act_id, m in plan.motions.items():
        if m.kind == "give":
            key = frozenset((act_id, str(m.params["partner"])))
            if key not in seen:
                seen.add(key)
                pairs.append((act_id, str(m.params["partner"])))
    starts = {a.start: a.id for a in plan.activities}
    for c in plan.constraints:
        if c.lo == 0 == c.hi and c.source in starts and c.target in starts:
            x, y = starts[c.source], starts[c.target]
            key = frozenset((x, y))
            if key not in seen and trace.assignments.get(x) != trace.assignments.get(y):
                seen.add(key)
                pairs.append((x, y))
    return pairs


def _deadlines(plan: Plan) -> list[tuple[float, str]]:
    return [(c.hi, f"{c.target} <= {c.hi:g}") for c in plan.constraints if c.source == plan.epoch and c.hi < math.inf]


def render_gantt(plan: Plan, trace: Trace, path: str | Path, title: str | None = None) -> Path:
    """Draw the chart to ``path`` (PNG); returns the path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    agents = list(plan.agents)
    row = {a: len(agents) - 1 - i for i, a in enumerate(agents)}  # first agent on top
    windows = event_windows(plan, trace)
    times = {e: t for e, (t, _) in trace.events.items()}
    end = max([*times.values(), *(hi for _, hi in windows.values() if hi < math.inf), 1.0])
    deadlines = _deadlines(plan)
    horizon = max([end, *(t for t, _ in deadlines)]) * 1.04

    fig = Figure(figsize=(12, 1.6 + 1.5 * len(agents)), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    colour_of: dict[str, str] = {}
    for i, act in enumerate(plan.activities):
        m = plan.motions.get(act.id)
        colour_of[act.id] = _KIND_COLOURS.get(m.kind, _PALETTE[i % len(_PALETTE)]) if m else _PALETTE[i % len(_PALETTE)]

    def whisker(ev: str, y: float, colour: str) -> None:
        """The event's window as a capped line at height ``y``, the event itself as a dot on it."""
        if ev not in windows:
            return
        lo, hi = windows[ev]
        hi = min(hi, horizon)
        ax.plot([lo, hi], [y, y], color=colour, linewidth=2.2, alpha=0.55, zorder=1, solid_capstyle="butt")
        ax.plot([lo, lo], [y - 0.018, y + 0.018], color=colour, linewidth=1.2, zorder=1)
        ax.plot([hi, hi], [y - 0.018, y + 0.018], color=colour, linewidth=1.2, zorder=1)
        ax.plot([times[ev]], [y], marker="o", markersize=3.5, color="black", zorder=2)

    bar_h = 0.36
    nth: dict[str, int] = {}
    for act in sorted(plan.activities, key=lambda a: times.get(a.start, math.inf)):
        agent = trace.assignments.get(act.id)
        if agent not in row or act.start not in times:
            continue
        y = row[agent]
        k = nth[agent] = nth.get(agent, -1) + 1
        t0 = times[act.start]
        t1 = times.get(act.end)
        whisker(act.start, y + bar_h / 2 + 0.04 + 0.05 * k, colour_of[act.id])
        whisker(act.end, y - bar_h / 2 - 0.04 - 0.05 * k, colour_of[act.id])
        width = (t1 if t1 is not None else end) - t0
        hatch = None if t1 is not None else "//"
        ax.broken_barh(
            [(t0, width)],
            (y - bar_h / 2, bar_h),
            facecolors=colour_of[act.id],
            edgecolor="black",
            linewidth=0.8,
            zorder=3,
            hatch=hatch,
        )
        label = act.id
        if len(label) * 0.3 > width and "_" in label:  # about 0.3 s of plan time per character at this size
            label = label[: label.rindex("_")] + "\n" + label[label.rindex("_") :]
        ax.text(
            t0 + width / 2,
            y,
            label,
            ha="center",
            va="center",
            fontsize=7,
            color="white",
            zorder=4,
            clip_on=True,
            fontweight="bold",
        )
    for one, two in hand_overs(plan, trace):
        row_one, row_two = trace.assignments.get(one), trace.assignments.get(two)
        if row_one not in row or row_two not in row:
            continue
        for ev_x, ev_y in (
            (plan.activity(one).start, plan.activity(two).start),
            (plan.activity(one).end, plan.activity(two).end),
        ):
            if ev_x in times and ev_y in times:
                ax.annotate(
                    "",
                    xy=(times[ev_y], row[row_two]),
                    xytext=(times[ev_x], row[row_one]),
                    arrowprops={"arrowstyle": "<->", "color": "#3a9d5d", "linewidth": 1.6, "shrinkA": 9, "shrinkB": 9},
                    zorder=5,
                )
    for ev in plan.free_events:
        if ev in times:
            ax.axvline(times[ev], color="gray", linestyle="--", linewidth=0.9, zorder=0)
            ax.text(times[ev], len(agents) - 0.36, f" {ev} {times[ev]:.2f}", fontsize=8, color="gray", va="bottom")
    for t, label in deadlines:
        ax.axvline(t, color="red", linewidth=1.2, zorder=0)
        ax.text(t, -0.66, f"deadline {label} ", fontsize=8, color="red", ha="right", va="bottom")
    ax.set_yticks([row[a] for a in agents], agents)
    ax.set_ylim(-0.72, len(agents) - 0.28)
    ax.set_xlim(0, horizon)
    ax.set_xlabel("plan time (s)")
    ax.grid(axis="x", color="#dddddd", zorder=0)
    bad = check_trace(plan, trace)
    missing = [e for e in plan.events if e not in times]
    state = "valid execution" if not bad else f"INVALID ({len(bad)} violations)"
    if missing:
        state += f", {len(missing)} events never executed"
    ax.set_title(title or f"{plan.name}: {state}", fontsize=10)
    from matplotlib.lines import Line2D

    legend: list[Patch | Line2D] = [
        Line2D([], [], color="gray", linewidth=2.2, label="window of the start (above)\nor end (below) event"),
        Line2D([], [], color="black", marker="o", markersize=3.5, linewidth=0, label="when it ran"),
        Line2D([], [], color="#3a9d5d", marker="$\\leftrightarrow$", linewidth=0, label="hand-over"),
    ]
    kinds = sorted({m.kind for m in plan.motions.values()} & set(_KIND_COLOURS))
    legend += [Patch(facecolor=_KIND_COLOURS[k], label="give / take" if k == "give" else k) for k in kinds if k != "take"]
    ax.legend(handles=legend, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m chaski_core.gantt PLAN TRACE -o OUT.png``; exit 2 on bad input."""
    p = argparse.ArgumentParser(prog="python -m chaski_core.gantt", description="draw a trace as a Gantt chart")
    p.add_argument("plan")
    p.add_argument("trace")
    p.add_argument("-o", "--output", default="gantt.png")
    args = p.parse_args(argv)
    try:
        out = render_gantt(load_plan(args.plan), load_trace(args.trace), args.output)
    except ChaskiError as exc:
        print(f"gantt: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
