"""The compiled propagation of the D-aware bounds (``kernels.relax_sweeps``) against the numpy steps
it replaced (``SettleWindows._d_relax_numpy``), bit for bit: every propagation that simulated runs
make (the two-arm plan, a loose n = 16 plan, fig. 2, three agents; D = 20 and 300 ms) is made both
ways from the same bounds, and the bounds, the events moved and what the call returns must agree
to the last bit. The kernel is compiled once, for one signature, without fast-math."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable, kernels, settle
from chaski_core.dispatch.common import FloatArray
from chaski_core.dispatch.settle import SettleWindows
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent


def _doc(plan: str) -> dict[str, Any]:
    if plan == "n16":
        return random_plan(16, 2, 1)  # loose: 1501-5000 candidates
    doc: dict[str, Any] = yaml.safe_load((ROOT / "plans" / f"{plan}.yaml").read_text())
    doc.pop("motions", None)
    return doc


def _bits(a: FloatArray) -> bytes:
    return np.ascontiguousarray(a).tobytes()


def _checked_run(plan: str, d: float, seed: int, monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """Simulate ``plan`` under D = ``d``, making every propagation with the numpy steps first, on
    copies of the bounds it reads, then with the kernel; counts the propagations, those that moved
    some bound, and the events moved."""
    table = CandidateTable.from_compiled(ica_map(parse_plan(_doc(plan))))
    compiled = SettleWindows._d_relax_steps
    seen = {"calls": 0, "moved": 0, "events": 0, "columns": 0, "steps": 0}

    def checked(
        self: SettleWindows,
        later: set[int],
        earlier: set[int] | None = None,
        worked: tuple[FloatArray, FloatArray] | None = None,
    ) -> Iterator[str | None]:
        assert self._d_e is not None and self._d_lt is not None
        whole = (self._d_e, self._d_lt)
        self._d_e, self._d_lt = self._d_e.copy(), self._d_lt.copy()
        copied = None if worked is None else (worked[0].copy(), worked[1].copy())
        want = self._d_relax_numpy(set(later), None if earlier is None else set(earlier), copied)
        want_moved = self._relaxed
        ref = (self._d_e, self._d_lt) if copied is None else copied
        self._d_e, self._d_lt = whole
        steps = compiled(self, later, earlier, worked)
        while True:  # the compiled sweeps, a few rounds per step, as the calls take them
            try:
                said = next(steps)
            except StopIteration as end:
                got: set[int] = end.value
                break
            seen["steps"] += 1
            yield said
        out = (self._d_e, self._d_lt) if worked is None else worked
        assert got == want and self._relaxed == want_moved
        assert _bits(out[0]) == _bits(ref[0]) and _bits(out[1]) == _bits(ref[1])
        if worked is not None:  # and the whole arrays, which the caller writes back from these
            assert _bits(self._d_e) == _bits(whole[0]) and _bits(self._d_lt) == _bits(whole[1])
        seen["calls"] += 1
        seen["moved"] += bool(got)
        seen["events"] += len(got)
        seen["columns"] += out[0].shape[1]
        return got

    monkeypatch.setattr(SettleWindows, "_d_relax_steps", checked)
    simulate(table, SimConfig(seed=seed, settle=d, delay=0.005, jitter=0.005))
    return seen


@pytest.mark.parametrize("d", [0.02, 0.3])
@pytest.mark.parametrize("plan", ["barrett_two_arm", "n16", "paper_fig2", "three_agents"])
def test_every_propagation_of_simulated_runs_is_the_numpy_steps_bit_for_bit(
    plan: str, d: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert kernels.relax_sweeps is not None and settle.KERNEL  # numba is pinned: the fallback is for images without it
    seen = _checked_run(plan, d, 1, monkeypatch)
    # the epoch's bounds (every pending event propagated) and updates after it, some moving bounds
    assert seen["calls"] >= 3 and seen["moved"] >= 2 and seen["events"] >= 10, seen


@pytest.mark.parametrize("plan", ["barrett_two_arm", "n16"])
def test_the_propagation_a_stack_per_step_is_the_numpy_steps_bit_for_bit(plan: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # the sweeps stop after every stack they read, inside a round's passes, and go on in the next
    # step (``RELAX_WORK``), freezing columns from the second round on: the same bits as the numpy
    # steps taken in one go
    monkeypatch.setattr(settle, "RELAX_WORK", 1)
    monkeypatch.setattr(settle, "FREEZE_ROUND", 2)
    monkeypatch.setattr(settle, "FREEZE_MIN", 1)
    seen = _checked_run(plan, 0.3, 1, monkeypatch)
    assert seen["moved"] >= 2 and seen["steps"] >= 2 * seen["calls"], seen


def test_the_propagation_freezing_columns_is_the_kernel_stepping_every_column(monkeypatch: pytest.MonkeyPatch) -> None:
    # the numpy steps go on over the unsettled columns alone from the second round (as many as
    # possible): the kernel, which steps every column, gives the same bits
    monkeypatch.setattr(settle, "FREEZE_ROUND", 2)
    monkeypatch.setattr(settle, "FREEZE_MIN", 1)
    seen = _checked_run("n16", 0.3, 2, monkeypatch)
    assert seen["moved"] >= 2, seen


def test_the_kernel_is_compiled_once_for_one_signature_and_without_fast_math() -> None:
    kernel: Any = kernels.relax_sweeps
    assert kernel is not None
    assert len(kernel.signatures) == 1
    assert not kernel.targetoptions.get("fastmath")
    with pytest.raises(TypeError):  # another type is refused, never compiled during a call
        kernel(np.zeros((1, 1), dtype=np.float32), *([None] * 29))


def test_without_the_kernel_runs_decide_alike(monkeypatch: pytest.MonkeyPatch) -> None:
    table = CandidateTable.from_compiled(ica_map(parse_plan(_doc("three_agents"))))
    cfg = SimConfig(seed=3, settle=0.3, delay=0.005, jitter=0.005)
    a = simulate(table, cfg)
    monkeypatch.setattr(settle, "KERNEL", False)
    b = simulate(CandidateTable.from_compiled(ica_map(parse_plan(_doc("three_agents")))), cfg)
    assert a.histories == b.histories and a.logs == b.logs and a.stats == b.stats


SPECIALS = np.array([0.0, -0.0, np.nan, -np.nan, 1.0, -1.0, np.inf, -np.inf, 2.5, 2.5 + 1e-7])


def _two_events(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every pair of ``values`` as one column each (then a column whose step must open)."""
    a = np.append(np.repeat(values, values.size), 0.0)
    b = np.append(np.tile(values, values.size), 0.0)
    return a, b


def _call(e: FloatArray, lt: FloatArray, stacks: list[list[int]], w: FloatArray, down: list[int], up: list[int]) -> None:
    n, m = e.shape
    start = np.cumsum([0, *map(len, stacks)]).astype(np.int64)
    ys = np.array([y for s in stacks for y in s], dtype=np.int64)
    first = np.cumsum([0, *np.bincount(ys, minlength=n).tolist()]).astype(np.int64)
    pred = np.array([z for y in range(n) for z in range(n) if y in stacks[z]], dtype=np.int64)
    flags = [np.isin(np.arange(n), x) for x in (down, up)]
    assert kernels.relax_sweeps is not None
    kernels.relax_sweeps(
        e, lt, ys, start, w, np.arange(m, dtype=np.int64), first, pred, np.ones(n, dtype=bool), *flags,
        1e-6, settle.STACK_WIDTH, 99, 64, np.zeros((n, m)), w.copy(), np.zeros(ys.size, dtype=bool),
        np.zeros(n, dtype=bool), np.zeros(n, dtype=bool),
        np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int64), np.full(n, -1, dtype=np.int64), np.zeros(9, dtype=np.int64),
        1 << 30, np.empty(3 * n * m), np.empty(ys.size * m), np.empty(2 * m, dtype=np.int64), np.zeros(ys.size, dtype=bool),
        np.zeros(2 * n, dtype=bool),
    )  # fmt: skip


def test_a_floor_raises_as_np_maximum_on_ties_signed_zeros_and_nans() -> None:
    # event 1 waits on event 0 (weight 0): its earliest times go to np.maximum(e[1], e[0] - 0)
    e0, e1 = _two_events(SPECIALS)
    e1[-1], e0[-1] = 0.0, 1.0  # the last column opens the step
    e = np.stack([e0, e1])
    lt = np.full_like(e, np.inf)
    _call(e, lt, [[], [0]], np.zeros((1, e.shape[1])), [], [0])
    want = np.maximum(e1, e0 - 0.0)
    assert e[1].tobytes() == want.tobytes() and e[0].tobytes() == e0.tobytes()


def test_a_cap_lowers_as_np_minimum_on_ties_signed_zeros_and_nans() -> None:
    # event 1 must not come before event 0 by much (weight 0): lt[0] goes to np.minimum(lt[0], lt[1] + 0)
    lt0, lt1 = _two_events(SPECIALS)
    lt0[-1], lt1[-1] = 1.0, 0.0  # the last column opens the step
    lt = np.stack([lt0, lt1])
    e = np.full_like(lt, -np.inf)
    _call(e, lt, [[], [0]], np.zeros((1, lt.shape[1])), [1], [])
    want = np.minimum(lt0, lt1 + 0.0)
    assert lt[0].tobytes() == want.tobytes() and lt[1].tobytes() == lt1.tobytes()


def test_a_step_no_column_opens_changes_no_bit() -> None:
    # below the tolerance everywhere: the gate keeps every column as it was, even those a hair off
    e = np.array([[1.0, 2.0], [1.0 - 5e-7, 2.0]])
    lt = np.full_like(e, np.inf)
    _call(e, lt, [[], [0]], np.zeros((1, 2)), [], [0])
    assert e[1].tolist() == [1.0 - 5e-7, 2.0]
