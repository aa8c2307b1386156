"""The grant rule's room (``RobotPromises._room_now``: per candidate, the claim times that keep every
promise), which bounds the claim by each running promise's distances on the columns they hold
alone, against the computation over every candidate it replaced (rows of +inf elsewhere, the
distances' full rows), bit for bit, at every claim of simulated runs."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable
from chaski_core.dispatch.common import TIME_EPS, BoolArray, FloatArray
from chaski_core.dispatch.promises import RobotPromises
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent

Room = tuple[BoolArray, FloatArray, FloatArray] | None


def _full(self: RobotPromises, events: Sequence[int]) -> Room:
    """``_room_now`` over every candidate, as it was computed before (the distances' full rows)."""
    t = self.state.table
    starts = [int(t.act_of_event[x]) for x in events if t.is_start[x]]
    new = [j for j in starts if int(t.end_ev[j]) not in events]
    if not self.finish and not new:
        return None
    skip = frozenset(j for j in (int(t.act_of_event[x]) for x in events if t.is_end[x]) if j in self.finish)
    w = self._witnesses(skip)
    if not w.any():
        return None
    a = np.full(t.K, -np.inf)
    b = np.full(t.K, np.inf)
    ev = list(events)
    d_lo = self.windows.d_bounds()[0]
    for j in sorted(self.finish):
        if j in skip:
            continue
        lo, hi = self.finish[j]
        p = self._pdist[j]
        first = np.maximum(lo + self.settle, d_lo[int(t.end_ev[j])])  # its end claimed no sooner
        np.maximum(a, hi + p.lag - p.to[ev].min(axis=0), out=a)
        np.minimum(b, first + p.fr[ev].min(axis=0), out=b)
    for j in new:
        lo_j, hi_j, lag = self._window_for(j, skip)
        who = t.perf_k[j]
        dmin, dmax = t.shortest[j][who], t.longest[j][who]
        w = w & (lo_j <= hi_j + TIME_EPS)
        np.maximum(a, lo_j - dmax + lag, out=a)
        np.minimum(b, np.minimum(hi_j, hi_j - dmin + lag), out=b)
    return w, a, b


def _checked_runs(doc: dict[str, Any], seeds: tuple[int, ...]) -> Iterator[int]:
    """Simulate ``doc`` under ``seeds`` checking every room computed; yields per run how many were
    computed with running promises to keep."""
    table = CandidateTable.from_compiled(ica_map(parse_plan(doc)))
    inner = RobotPromises._room_now
    kept = [0]

    def checked(self: RobotPromises, events: Sequence[int]) -> Room:
        got = inner(self, events)
        want = _full(self, events)
        assert (got is None) == (want is None)
        if got is not None and want is not None:
            assert all(g.tobytes() == w.tobytes() for g, w in zip(got, want, strict=True))
            kept[0] += bool(self.finish)
        return got

    RobotPromises._room_now = checked  # type: ignore[method-assign]
    try:
        for seed in seeds:
            kept[0] = 0
            result = simulate(table, SimConfig(seed=seed, delay=0.005, jitter=0.005))
            assert result.completed, result.reason
            yield kept[0]
    finally:
        RobotPromises._room_now = inner  # type: ignore[method-assign]


def _plan(name: str) -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load((ROOT / "plans" / f"{name}.yaml").read_text())
    doc.pop("motions", None)
    return doc


@pytest.mark.parametrize("plan", ["paper_fig2", "three_agents", "either_does_either"])
def test_the_room_of_simulated_runs_is_the_computation_over_every_candidate(plan: str) -> None:
    assert any(n for n in _checked_runs(_plan(plan), (1, 2)))


def test_the_room_of_a_two_arm_run_and_a_loose_n16_run_is_the_computation_over_every_candidate() -> None:
    assert all(n > 0 for n in _checked_runs(_plan("barrett_two_arm"), (5,)))
    assert all(n > 0 for n in _checked_runs(random_plan(16, 2, 1), (2,)))
