"""The shortcuts of ``SettleWindows._d_update`` and ``_d_relax`` give what the work they skip gives.

The window gate (``settle.WINDOW_GATE``) reads a touched event's window only when it can move the
bounds: each gated update is checked, on a copy of the dispatcher's windows taken just before it,
against the same update with every window read (the update as first written), every D-aware bound
bit for bit; whole runs decide alike either way. An update on a cut of the columns puts back every
bound it moved. ``_unsettled`` stops looking past a limit: it must give the whole set whenever that
set is within the limit, and more than the limit otherwise. The doomed candidates, whose crossing
the updates keep from the rows they moved, are those whose bounds cross as they are.
"""

from __future__ import annotations

import copy
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from chaski_core import ica_map, parse_plan
from chaski_core.dispatch import CandidateTable
from chaski_core.dispatch import settle as settle_module
from chaski_core.dispatch.common import TIME_EPS
from chaski_core.dispatch.settle import SettleWindows
from chaski_core.dispatch.slices import drain
from chaski_core.dispatch.state import ExecutionState
from chaski_core.families import generate
from chaski_core.sim import SimConfig, simulate

RUNS = (("paper", 1, 0.05), ("milestones", 1, 0.5), ("tight", 1, 0.3), ("three", 0, 0.3))


@pytest.fixture(autouse=True)
def _numpy_steps(monkeypatch: pytest.MonkeyPatch) -> None:
    """These tests are of the numpy steps (the compiled ones are checked against them bit for bit:
    tests/test_dispatch_settle_kernel.py)."""
    monkeypatch.setattr(settle_module, "KERNEL", False)


def _bits(a: np.ndarray) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=np.float64).copy()
    out[np.isnan(out)] = np.nan
    return out.view(np.uint64)


def _table(family: str, seed: int) -> CandidateTable:
    return CandidateTable.from_compiled(ica_map(parse_plan(generate(family, seed))))


def _copy(sw: SettleWindows) -> SettleWindows:
    """A copy of ``sw`` and its state to update on its own (the table shared, no listeners)."""
    st = sw.state
    memo: dict[int, Any] = {id(st.table): st.table, id(st.on_move): [], id(st.on_owe): [], id(st.on_alive): []}
    if st._moving is not None:
        memo[id(st._moving)] = None  # a generator: not copied, and not read by an update
    return copy.deepcopy(sw, memo)


@pytest.mark.parametrize(("family", "seed", "settle"), RUNS)
def test_a_gated_update_gives_every_bound_the_update_reading_every_window_gives(
    family: str, seed: int, settle: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    table = _table(family, seed)
    update = SettleWindows._d_update_steps
    reads = {"gated": 0, "every": 0, "other": 0}
    mode = ["other"]
    window, window_at = ExecutionState.window, ExecutionState.window_at

    def counted(self: ExecutionState, x: int) -> Any:
        reads[mode[0]] += 1
        return window(self, x)

    def counted_at(self: ExecutionState, x: int, cols: np.ndarray) -> Any:
        reads[mode[0]] += 1
        return window_at(self, x, cols)

    checked = {"n": 0}

    def both(self: SettleWindows) -> Iterator[str | None]:
        truth = _copy(self)
        mode[0] = "every"
        with monkeypatch.context() as m:
            m.setattr(settle_module, "WINDOW_GATE", False)
            drain(update(truth))
        mode[0] = "gated"
        yield from update(self)  # in its steps, as the calls take them (nothing else reads between)
        mode[0] = "other"
        assert self._d_e is not None and self._d_lt is not None and truth._d_e is not None and truth._d_lt is not None
        assert np.array_equal(_bits(self._d_e), _bits(truth._d_e)), f"update {checked['n']}: earliest times"
        assert np.array_equal(_bits(self._d_lt), _bits(truth._d_lt)), f"update {checked['n']}: latest times"
        assert self._d_cols is not None and truth._d_cols is not None
        assert np.array_equal(self._d_cols, truth._d_cols)
        checked["n"] += 1

    monkeypatch.setattr(ExecutionState, "window", counted)
    monkeypatch.setattr(ExecutionState, "window_at", counted_at)
    monkeypatch.setattr(SettleWindows, "_d_update_steps", both)
    result = simulate(table, SimConfig(seed=1, settle=settle, delay=0.005, jitter=0.005))
    assert result.completed
    assert checked["n"] >= 4
    assert reads["gated"] < reads["every"]  # some window was not read


@pytest.mark.parametrize(("family", "seed", "settle"), RUNS)
def test_runs_decide_alike_with_the_window_gate_or_without(
    family: str, seed: int, settle: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    table = _table(family, seed)
    for sim_seed in (1, 2):
        cfg = SimConfig(seed=sim_seed, settle=settle, delay=0.005, jitter=0.005, duplicate=0.3)
        a = simulate(table, cfg)
        with monkeypatch.context() as m:
            m.setattr(settle_module, "WINDOW_GATE", False)
            b = simulate(table, cfg)
        assert a.completed and a.histories == b.histories and a.logs == b.logs and a.stats == b.stats


@pytest.mark.parametrize(("family", "seed", "settle"), (("paper", 1, 0.05), ("tight", 1, 0.3), ("milestones", 1, 0.5)))
def test_unsettled_with_a_limit_is_the_whole_set_or_more_than_the_limit(
    family: str, seed: int, settle: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    table = _table(family, seed)
    unsettled = SettleWindows._unsettled
    seen = {"within": 0, "past": 0}

    def checked(self: SettleWindows, e: Any, lt: Any, pending: Any, floors: Any, limit: Any = None, first: Any = ()) -> Any:
        got = unsettled(self, e, lt, pending, floors, limit, first)
        whole = unsettled(self, e, lt, pending, floors)  # the truth: every stack looked at
        if limit is None or whole.size <= limit:
            assert np.array_equal(got, whole)
            seen["within"] += 1
        else:
            assert got.size > limit
            seen["past"] += 1
        return got

    monkeypatch.setattr(settle_module, "FREEZE_MIN", 1)
    monkeypatch.setattr(settle_module, "FREEZE_ROUND", 2)
    monkeypatch.setattr(SettleWindows, "_unsettled", checked)
    for sim_seed in (1, 2):
        assert simulate(table, SimConfig(seed=sim_seed, settle=settle, delay=0.005, jitter=0.005)).completed
    assert seen["within"] + seen["past"] >= 1


@pytest.mark.parametrize(("family", "seed", "settle"), RUNS)
def test_an_update_on_some_columns_puts_back_every_bound_it_moved(
    family: str, seed: int, settle: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    # after an update that worked on a gathered cut of the columns, the whole arrays hold in those
    # columns what the cut holds (the put-back missed no moved row), and elsewhere what they held
    table = _table(family, seed)
    update = SettleWindows._d_update_steps
    seen = {"cut": 0}

    def checked(self: SettleWindows) -> Iterator[str | None]:
        assert self._d_e is not None and self._d_lt is not None
        before = (self._d_e.copy(), self._d_lt.copy())
        yield from update(self)
        w, cols = self._worked, self._d_cols
        if w is None or cols is None or w[0] is not cols:
            return  # every column worked in place, or the bounds reset
        seen["cut"] += 1
        others = np.ones(self._d_e.shape[1], dtype=bool)
        others[cols] = False
        for whole, cut, old in ((self._d_e, w[1], before[0]), (self._d_lt, w[2], before[1])):
            assert np.array_equal(_bits(whole[:, cols]), _bits(cut))
            if old.shape == whole.shape:  # no move onto fewer columns in between
                assert np.array_equal(_bits(whole[:, others]), _bits(old[:, others]))

    monkeypatch.setattr(SettleWindows, "_d_update_steps", checked)
    for sim_seed in (1, 2):
        assert simulate(table, SimConfig(seed=sim_seed, settle=settle, delay=0.005, jitter=0.005)).completed
    assert seen["cut"] >= 1


# runs with doomed live candidates (but the first)
@pytest.mark.parametrize(("family", "seed", "settle"), (*RUNS, ("paper", 1, 0.5)))
def test_the_doomed_candidates_are_those_whose_bounds_cross_now(
    family: str, seed: int, settle: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the crossing flags the updates keep (only the rows they moved looked at) against the bounds as
    # they are, every row of every live column looked at
    table = _table(family, seed)
    d_bounds = SettleWindows.d_bounds
    seen = {"after": 0, "doomed": 0}

    def checked(self: SettleWindows) -> Any:
        e, lt, doomed = d_bounds(self)
        if self.state.executed[self.state.table.epoch]:
            live = np.flatnonzero(self.state.alive)
            truth = np.zeros(self.state.table.K, dtype=bool)
            truth[live] = (e[:, live] > lt[:, live] + TIME_EPS).any(axis=0)
            assert np.array_equal(doomed, truth)
            seen["after"] += 1
            seen["doomed"] += int(truth.sum())
        return e, lt, doomed

    monkeypatch.setattr(SettleWindows, "d_bounds", checked)
    for sim_seed in (1, 2):
        assert simulate(table, SimConfig(seed=sim_seed, settle=settle, delay=0.005, jitter=0.005)).completed
    assert seen["after"] >= 4
    assert seen["doomed"] >= 1 or ((family, seed) == ("paper", 1) and settle < 0.1)
