"""The ways ``SettleWindows`` takes a step of the D-aware relaxation give the same bits.

A claim stack is taken as one [row, column] array on narrow tables and a row at a time on wide ones
(``settle.STACK_WIDTH``, ``settle.CAP_STACK_WIDTH`` for the caps); both must give, bit for bit, what the plain loop of ``np.maximum`` over
the rows gives (the relaxation as first written), signed zeros included, NaNs where they were;
and whole runs must keep every D-aware bound bit for bit whichever way is taken, and whether or
not the propagation goes on over the columns not yet settled alone (``settle.FREEZE_ROUND``).
The windows stacked before the epoch (``Dispatcher.prepare``) are those ``d_bounds`` stacks when
nothing was prepared.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.dispatch import CandidateTable, Dispatcher
from chaski_core.dispatch import settle as settle_module
from chaski_core.dispatch.settle import SettleWindows
from chaski_core.dispatch.state import ExecutionState
from chaski_core.families import generate
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(autouse=True)
def _numpy_steps(monkeypatch: pytest.MonkeyPatch) -> None:
    """These tests are of the numpy steps (the compiled ones are checked against them bit for bit:
    tests/test_dispatch_settle_kernel.py)."""
    monkeypatch.setattr(settle_module, "KERNEL", False)


def _bits(a: np.ndarray) -> np.ndarray:
    """The bits of ``a``, every NaN as one: a NaN's sign and payload are seen by nothing (it compares
    false, prints as nan), a zero's sign is (it prints as -0.0)."""
    out = np.ascontiguousarray(a, dtype=np.float64).copy()
    out[np.isnan(out)] = np.nan
    return out.view(np.uint64)


def _table(doc: dict[str, Any]) -> CandidateTable:
    return CandidateTable.from_compiled(ica_map(parse_plan(doc)))


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # inf - inf, on purpose
@pytest.mark.parametrize("width", [1, 7, 300, 4000])
def test_a_floor_is_the_row_by_row_maximum_bit_for_bit(width: int, monkeypatch: pytest.MonkeyPatch) -> None:
    table = _table(yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text()))
    sw = SettleWindows(ExecutionState(table, Dispatcher(table, table.agents[0]).config))
    rng = np.random.default_rng(width)
    values = np.array([0.0, -0.0, np.nan, np.inf, -np.inf, 1.0, 1.5, -2.0, 1e-7])
    for trial in range(40):
        n, r = 9, int(rng.integers(1, 8))
        e = values[rng.integers(0, values.size, (n, width))]
        ys = rng.permutation(n)[:r]
        w = values[rng.integers(0, values.size, (r, width))]
        rows = np.flatnonzero(rng.random(r) < 0.6)
        start = values[rng.integers(0, values.size, width)]
        # the reference: the loop of the first relaxation, one row at a time
        whole = np.subtract(e[ys[0]], w[0])
        for i in range(1, r):
            np.maximum(whole, e[ys[i]] - w[i], out=whole)
        raised = start.copy()
        for i in rows.tolist():
            np.maximum(raised, e[ys[i]] - w[i], out=raised)
        for stack_width in (0, 10**9):  # every step a row at a time, every step stacked
            monkeypatch.setattr(settle_module, "STACK_WIDTH", stack_width)
            got = sw._floor(e, ys, w)
            assert np.array_equal(_bits(got), _bits(whole)), (trial, stack_width)
            if rows.size:
                into = start.copy()
                sw._floor(e, ys, w, into, rows)
                assert np.array_equal(_bits(into), _bits(raised)), (trial, stack_width, "raised")


# plans under which the relaxation moves many columns per execution, at two settle intervals
# (and whether some propagation of theirs settles most columns before it ends)
RUNS = (("paper", 1, 0.05, True), ("milestones", 1, 0.3, False), ("tight", 1, 0.3, True))


@pytest.mark.parametrize(("family", "seed", "settle", "freezes"), RUNS)
def test_runs_keep_every_d_aware_bound_bit_for_bit_whichever_way_a_step_is_taken(
    family: str, seed: int, settle: float, freezes: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    table = _table(generate(family, seed))
    update = SettleWindows._d_update_steps

    def run(stack_width: int, freeze: int) -> tuple[list[tuple[str, np.ndarray, np.ndarray]], Any]:
        seen: list[tuple[str, np.ndarray, np.ndarray]] = []

        def spied(self: SettleWindows) -> Iterator[str | None]:
            yield from update(self)
            assert self._d_e is not None and self._d_lt is not None
            live = np.flatnonzero(self.state.alive)
            seen.append((self.config.agent, self._d_e[:, live].copy(), self._d_lt[:, live].copy()))

        with monkeypatch.context() as m:
            m.setattr(settle_module, "STACK_WIDTH", stack_width)
            m.setattr(settle_module, "CAP_STACK_WIDTH", stack_width)
            m.setattr(settle_module, "FREEZE_ROUND", freeze)
            m.setattr(settle_module, "FREEZE_MIN", 1)
            m.setattr(SettleWindows, "_d_update_steps", spied)
            result = simulate(table, SimConfig(seed=1, settle=settle, delay=0.005, jitter=0.005))
        return seen, result

    rows, a = run(0, 1)
    stacked, b = run(10**9, 1)
    assert a.completed and b.completed and a.histories == b.histories and a.logs == b.logs
    _same_bounds(rows, stacked)
    # and going on over the unsettled columns alone, from the second round on, against never
    frozen = {"n": 0}
    on = SettleWindows._stacks_on

    def counted(self: SettleWindows, live: np.ndarray) -> Any:
        frozen["n"] += 1
        return on(self, live)

    monkeypatch.setattr(SettleWindows, "_stacks_on", counted)
    early, c = run(10**9, 2)
    never, d = run(10**9, 10**9)
    assert c.histories == d.histories == a.histories and c.logs == d.logs == a.logs
    _same_bounds(early, never)
    _same_bounds(early, stacked)
    assert (frozen["n"] >= 1) == freezes  # some propagation went on over some columns alone


def _same_bounds(a: list[tuple[str, np.ndarray, np.ndarray]], b: list[tuple[str, np.ndarray, np.ndarray]]) -> None:
    assert len(a) == len(b) >= 4
    for i, ((who, e1, l1), (who2, e2, l2)) in enumerate(zip(a, b, strict=True)):
        assert who == who2
        assert np.array_equal(_bits(e1), _bits(e2)) and np.array_equal(_bits(l1), _bits(l2)), f"update {i}"


def test_the_windows_stacked_before_the_epoch_are_those_d_bounds_stacks_unprepared() -> None:
    table = _table(generate("paper", 1))
    prepared = Dispatcher(table, table.agents[0], settle=0.05)
    prepared.prepare()
    assert prepared.windows._d_plain is not None  # stacked ahead, not by the call that claims the epoch
    lazy = Dispatcher(table, table.agents[1], settle=0.05)  # never prepared: stacks them when asked
    assert lazy.windows._d_plain is None
    for a, b in zip(prepared.windows.d_bounds(), lazy.windows.d_bounds(), strict=True):
        assert np.array_equal(_bits(a), _bits(b))
    out = prepared.start(-1.0)
    assert out.wake_at is not None
