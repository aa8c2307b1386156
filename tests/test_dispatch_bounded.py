"""The work moved out of single calls (issue 9, every call bounded) gives what the work done in place gives.

Each structure is checked against the computation from scratch: the move onto the live candidates
made in slices (``CandidateTable.restrict_steps``, ``ExecutionState._maybe_reroot(step=True)``) and
the claim stacks it cuts ahead against stacks built on the cut table itself; the state right after
the epoch prepared before it (``ExecutionState._prepare_epoch``) against propagating the epoch; the
windows read on some candidates only (``window_at``, ``upper_at``) against the whole windows.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from test_dispatch_table import _from_scratch, _same, _same_layout

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable, Dispatcher
from chaski_core.dispatch import state as state_module
from chaski_core.dispatch.common import TIME_EPS
from chaski_core.dispatch.settle import SettleWindows
from chaski_core.dispatch.state import ExecutionState
from chaski_core.families import generate
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent
DOCS: dict[str, dict[str, Any]] = {
    "fig2": yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text()),
    "paper-style": generate("paper", 1),
    "random-10": random_plan(10, 2, 3),
}


def _table(name: str) -> CandidateTable:
    return CandidateTable.from_compiled(ica_map(parse_plan(DOCS[name])))


@pytest.mark.parametrize("name", sorted(DOCS))
def test_a_move_in_slices_is_the_cut_from_scratch_with_the_claim_stacks_of_the_cut_table(name: str) -> None:
    table = _table(name)
    d = Dispatcher(table, table.agents[0], settle=0.02)
    d.start(-1.0)  # the D-aware bounds after the epoch: every claim stack is on the table now
    assert len(table.claim_cache) == table.n
    rng = np.random.default_rng(3)
    keep = rng.random(table.K) < 0.3
    keep[rng.integers(table.K)] = True
    steps = table.restrict_steps(keep)
    slices = 0
    while True:
        try:
            assert next(steps) >= 0
            slices += 1
        except StopIteration as made:
            sub, ub_from, lb_from = made.value
            break
    assert slices >= 5  # it pauses: a move is spread over calls
    ref, ref_ub, ref_lb = _from_scratch(table, keep)
    _same_layout(sub, ref)
    _same(ub_from, ref_ub, "ub_from")
    _same(lb_from, ref_lb, "lb_from")
    assert table.restrict(keep)[0] is sub  # cached as ``restrict`` caches it
    # the stacks cut ahead are the stacks the cut table gives from its own layout, row for row
    fresh = SettleWindows(ExecutionState(sub, d.config))
    for (settle, z), (ys, w) in sub.claim_cache.items():
        assert settle == 0.02
        built = dict(fresh._claim_edges(z))
        for y, row in zip(ys.tolist(), w, strict=True):
            _same(row, built.get(y, np.full(sub.K, np.inf)), f"stack of {z} to {y}")
        assert set(built) <= set(ys.tolist())


def test_a_dispatcher_that_moves_a_slice_per_call_ends_on_the_same_table_as_one_that_moves_at_once(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(state_module, "MOVE_SLICE", 1)  # a slice per call: this plan's move is small
    table = _table("paper-style")
    d = Dispatcher(table, table.agents[0], settle=0.02, reroot=1.0)
    d.start(-1.0)
    keep = np.zeros(table.K, dtype=bool)
    keep[:: max(1, table.K // 7)] = True
    d.state._set_alive(keep, "dropped by the test")
    d.state._maybe_reroot(defer=True)  # falls due, owed
    calls = 0
    while d.state._owed:
        before = d.table
        d.state._maybe_reroot(step=True)
        calls += 1
        assert d.table is before or not d.state._owed  # the table changes only when a move is made
    assert calls > 1 and d.stats.reroots == 1
    _same_layout(d.table, _from_scratch(table, keep)[0])
    assert int(keep.sum()) == d.table.K and d.alive.all()


@pytest.mark.parametrize("name", sorted(DOCS))
def test_the_state_prepared_before_the_epoch_is_the_epoch_propagated(name: str, propagations: list[int]) -> None:
    table = _table(name)
    d = Dispatcher(table, table.agents[0], settle=0.02)
    d.start(-1.0)
    assert table.after_epoch is not None
    kept = table.after_epoch
    propagated = propagations
    propagated.clear()  # counted from here: the start above propagated as it prepared
    adopted = ExecutionState(table, d.config)
    adopted._apply([table.epoch], [0], 0.0, adopted.alive.copy())
    assert not propagated  # taken as prepared
    plain = ExecutionState(table, d.config)
    plain.skip_prepared_epoch()  # propagated, the table's prepared state left as it is
    plain._apply([table.epoch], [0], 0.0, plain.alive.copy())
    assert propagated == [table.epoch] and table.after_epoch is kept
    for name_ in ("lb_s", "ub_s", "lb_flat", "ub_flat", "executed", "by", "alive"):
        _same(getattr(adopted, name_), getattr(plain, name_), name_)
    assert np.array_equal(adopted.time, plain.time, equal_nan=True)
    # the dispatcher's own copies of those bounds, taken at its epoch, are the same values too
    d.state._apply([table.epoch], [0], 0.0, d.state.alive.copy())
    for name_ in ("lb_s", "ub_s", "lb_flat", "ub_flat"):
        _same(getattr(d.state, name_), getattr(plain, name_), f"dispatcher {name_}")
    assert d.state.lb_flat is not table.after_epoch[2]  # its own: the table's stays as it was
    for x in range(table.n):
        _same(adopted.window(x), plain.window(x), f"window {x}")
        _same(adopted.enabled(x, table.partners[x]), plain.enabled(x, table.partners[x]), f"enabled {x}")
    # an epoch claimed at another time (a peer's claim within the tolerance of 0) is propagated as ever
    late = ExecutionState(table, d.config)
    late._apply([table.epoch], [0], 1e-7, late.alive.copy())
    assert not late._window_cache and late.lb_s[table.epoch] == 1e-7


@pytest.mark.parametrize("name", sorted(DOCS))
def test_windows_read_on_some_candidates_are_those_of_the_whole_windows(name: str) -> None:
    table = _table(name)
    rng = np.random.default_rng(5)
    s = ExecutionState(table, Dispatcher(table, table.agents[0]).config)
    s._apply([table.epoch], [0], 0.0, s.alive.copy())
    x0 = next(x for x in s.frontier())
    s._apply([x0], [0], float(s.window(x0)[0].max()) + 0.5, s.alive.copy())
    cols = np.flatnonzero(rng.random(table.K) < 0.4)
    for x in range(table.n):
        s._window_cache.pop(x, None)  # read from the folded slots, not from a whole window
        lb, ub = s.window_at(x, cols)
        up = s.upper_at(x, cols)
        assert x not in s._window_cache
        whole = s.window(x)
        _same((lb, ub, up), (whole[0][cols], whole[1][cols], whole[1][cols]), f"window {x}")
        _same(s.window_at(x, cols), (whole[0][cols], whole[1][cols]), f"cached window {x}")


def test_runs_that_move_in_slices_decide_as_runs_that_never_move() -> None:
    # the move changes no decision, whenever it is made: the histories and logs of runs that stay
    # on the whole table (reroot 0) are those of runs that move, in slices, onto the live candidates
    table = _table("paper-style")
    moved = 0
    for seed in (1, 2, 3):
        cfg = SimConfig(seed=seed, delay=0.005, jitter=0.005)
        a = simulate(table, cfg)
        b = simulate(table, replace(cfg, reroot=0.0))
        assert a.completed == b.completed and a.histories == b.histories and a.logs == b.logs
        moved += sum(st["reroots"] for st in a.stats.values())
        assert all(st["reroots"] == 0 for st in b.stats.values())
    assert moved >= 1


# plans and settle intervals under which an execution falls outside some live candidates' D-aware
# bounds (a few of them: the columns recomputed alone), in the runs of seeds 1 and 2
REWORKED = (("three", 0, 0.3), ("tight", 1, 0.3), ("paper", 1, 0.5), ("milestones", 1, 0.5))


@pytest.mark.parametrize(("family", "seed", "settle"), REWORKED)
def test_columns_recomputed_alone_hold_the_bounds_every_column_recomputed_gives(
    family: str, seed: int, settle: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    # after every update that recomputed some columns from scratch (the others updated in place),
    # the bounds of every live candidate are bit for bit those of ``_d_reset``, which recomputes
    # every column worked on from scratch: the update's result before it had the shortcut
    table = CandidateTable.from_compiled(ica_map(parse_plan(generate(family, seed))))
    update, rework = SettleWindows._d_update_steps, SettleWindows._d_rework
    seen = {"updates": 0, "columns": 0}

    def spy_rework(self: SettleWindows, sub: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        seen["columns"] += sub.size
        seen["now"] = 1
        return rework(self, sub)

    def checked(self: SettleWindows) -> Iterator[str | None]:
        seen["now"] = 0
        yield from update(self)
        if not seen["now"]:
            return
        seen["updates"] += 1
        whole = copy.copy(self)
        whole._d_stacks = {}
        whole._d_reset()
        assert whole._d_e is not self._d_e and self._d_e is not None and self._d_lt is not None
        assert whole._d_e is not None and whole._d_lt is not None
        live = np.flatnonzero(self.state.alive)
        pending = ~self.state.executed
        ours = (self._d_e[:, live], self._d_lt[:, live])
        theirs = (whole._d_e[:, live], whole._d_lt[:, live])
        # the unexecuted events' bounds: the same infinities, and the finite ones within TIME_EPS,
        # almost always bit for bit. Not exact by construction (the relaxation's TIME_EPS gate lets
        # a column take another's sub-TIME_EPS step, settle.py's docstring): seen once, 2026-12-20,
        # one bound of 14 off by 1.8e-15 (tight-1, a run whose robot draws had shifted)
        for full_a, full_b in zip(ours, theirs, strict=True):
            a, b = full_a[pending], full_b[pending]
            assert np.array_equal(np.isposinf(a), np.isposinf(b)) and np.array_equal(np.isneginf(a), np.isneginf(b))
            fin = np.isfinite(a)
            assert np.array_equal(fin, np.isfinite(b)), "D-aware bounds of the unexecuted events: finite in one only"
            assert np.abs(a[fin] - b[fin]).max(initial=0.0) <= TIME_EPS, "D-aware bounds of the unexecuted events"
        # an executed event's bounds in a column updated in place are its time within TIME_EPS: an
        # update tightens a bound only by more than that (the reset takes the time as it comes);
        # nothing propagates from them (``_d_relax`` starts from the unexecuted events alone)
        for a, b in zip(ours, theirs, strict=True):
            assert np.abs(a[~pending] - b[~pending]).max(initial=0.0) <= TIME_EPS

    monkeypatch.setattr(SettleWindows, "_d_update_steps", checked)
    monkeypatch.setattr(SettleWindows, "_d_rework", spy_rework)
    for sim_seed in (1, 2):
        assert simulate(table, SimConfig(seed=sim_seed, settle=settle, delay=0.003, jitter=0.002)).completed
    assert seen["updates"] >= 1 and seen["columns"] >= 1  # the shortcut was taken


@pytest.mark.parametrize(("family", "seed", "settle"), REWORKED)
def test_runs_that_recompute_some_columns_decide_as_runs_that_recompute_every_column(
    family: str, seed: int, settle: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    table = CandidateTable.from_compiled(ica_map(parse_plan(generate(family, seed))))
    for sim_seed in (1, 2):
        cfg = SimConfig(seed=sim_seed, settle=settle, delay=0.005, jitter=0.005, duplicate=0.3)
        a = simulate(table, cfg)
        with monkeypatch.context() as m:
            m.setattr(SettleWindows, "rework_share", 0.0)  # any column assuming otherwise: every column
            b = simulate(table, cfg)
        assert a.completed and a.histories == b.histories and a.logs == b.logs and a.stats == b.stats
