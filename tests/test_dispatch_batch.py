"""The compiled reads of the D-aware update (``kernels.gather_columns``, ``kernels.tighten_row``) against
numpy written out here, bit for bit: random rows with signed zeros, NaNs, infinities and values a
hair either side of the time tolerance, reads of the "none" value (a negative read), with and
without the S bound; and on every update of simulated runs (the two-arm plan, a loose n = 16 plan),
each compiled read checked against the room's numpy reference (``SettleWindows._tighten_numpy``,
``_gather_numpy``) on the same arguments. Without numba the references serve: the same decisions."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable, kernels
from chaski_core.dispatch.common import FloatArray, IntArray
from chaski_core.dispatch.settle import SettleWindows
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent
EPS = 1e-6
#: the values a row or a window may hold, ties and tolerance edges included
VALUES = np.array(
    [0.0, -0.0, np.nan, -np.nan, np.inf, -np.inf, 1.0, 1.0 + EPS, np.nextafter(1.0 + EPS, 9.0), 1.0 - EPS, 2.5, EPS]
)


def _bits(a: FloatArray) -> list[int]:
    out: list[int] = np.ascontiguousarray(a).view(np.uint64).tolist()
    return out


def _numpy_tighten(
    src: FloatArray, reads: npt.NDArray[np.int32] | None, cols: IntArray, s: float | None, row: FloatArray, lower: bool
) -> tuple[bool, FloatArray]:
    """The window read, tested and applied as numpy passes: what the kernel must give."""
    v = src[reads[cols]] if reads is not None else src[cols]
    if s is not None:
        v = np.maximum(s, v) if lower else np.minimum(s, v)
    out = row.copy()
    past = bool((v > out + EPS).any() if lower else (v < out - EPS).any())
    if past:
        (np.maximum if lower else np.minimum)(out, v, out=out)
    return past, out


@pytest.mark.parametrize("seed", range(4))
def test_tighten_row_is_numpy_on_ties_signed_zeros_nans_and_none_values(seed: int) -> None:
    tighten: Any = kernels.tighten_row
    assert tighten is not None  # numba is pinned
    rng = np.random.default_rng(seed)
    moved = kept = 0
    for _ in range(400):
        m = int(rng.integers(1, 30))
        k = m + int(rng.integers(0, 20))
        slots = int(rng.integers(1, 25))
        src = rng.choice(VALUES, slots + 1)  # the last: the "none" value, read by -1
        reads = rng.integers(-1, slots, k).astype(np.int32)
        cols = np.sort(rng.choice(k, m, replace=False)).astype(np.int64)
        row = rng.choice(VALUES, m)
        s = float(rng.choice(VALUES))
        whole = rng.choice(VALUES, k)  # a window kept whole, read at the columns alone
        for lower in (True, False):
            for with_s in (True, False):
                want = _numpy_tighten(src, reads, cols, s if with_s else None, row, lower)
                got = row.copy()
                assert tighten(src, reads, cols, s, with_s, got, EPS, lower) == want[0]
                assert _bits(got) == _bits(want[1])
                moved, kept = moved + want[0], kept + (not want[0])
            want = _numpy_tighten(whole, None, cols, None, row, lower)
            got = row.copy()
            assert tighten(whole, np.zeros(0, dtype=np.int32), cols, 0.0, False, got, EPS, lower) == want[0]
            assert _bits(got) == _bits(want[1])
    assert moved and kept  # both outcomes were tested


def test_gather_columns_is_a_take_per_row() -> None:
    gather: Any = kernels.gather_columns
    assert gather is not None
    rng = np.random.default_rng(5)
    e, lt = rng.choice(VALUES, (7, 90)), rng.choice(VALUES, (7, 90))
    for picked in (np.arange(90), np.array([0, 89]), np.sort(rng.choice(90, 33, replace=False)), np.zeros(0)):
        cols = picked.astype(np.int64)
        pages = np.full((2, 7 * 90), 7.0)
        e_c, lt_c = pages[0, : 7 * cols.size].reshape(7, -1), pages[1, : 7 * cols.size].reshape(7, -1)
        gather(e, lt, cols, e_c, lt_c)
        assert _bits(e_c) == _bits(e[:, cols]) and _bits(lt_c) == _bits(lt[:, cols])


def test_the_kernels_are_compiled_once_for_one_signature_and_without_fast_math() -> None:
    for kernel in (kernels.gather_columns, kernels.tighten_row):
        k: Any = kernel
        assert k is not None and len(k.signatures) == 1
        assert not k.targetoptions.get("fastmath")
    with pytest.raises(TypeError):  # another type is refused, never compiled during a call
        k(np.zeros(3), np.zeros(3, dtype=np.int64), np.zeros(1, dtype=np.int64), 0.0, True, np.zeros(1), EPS, True)


def _plans() -> list[dict[str, Any]]:
    two_arm = yaml.safe_load((ROOT / "plans" / "barrett_two_arm.yaml").read_text())
    two_arm.pop("motions", None)
    return [two_arm, random_plan(16, 2, 1)]


def test_every_read_of_the_updates_of_simulated_runs_is_the_numpy_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    checked = {"tighten": 0, "moved": 0, "gather": 0, "columns": 0}
    tighten, gather = SettleWindows._tighten, SettleWindows._gather

    def checked_tighten(self: SettleWindows, x: int, side: int, cols: IntArray, row: FloatArray) -> bool:
        ref = row.copy()
        want = self._tighten_numpy(x, side, cols, ref)
        got = tighten(self, x, side, cols, row)
        assert got == want and _bits(row) == _bits(ref)
        checked["tighten"] += 1
        checked["moved"] += got
        return got

    def checked_gather(self: SettleWindows, cols: IntArray) -> tuple[FloatArray, FloatArray]:
        e_c, lt_c = gather(self, cols)
        assert self._d_e is not None and self._d_lt is not None
        assert _bits(e_c) == _bits(self._d_e[:, cols]) and _bits(lt_c) == _bits(self._d_lt[:, cols])
        checked["gather"] += 1
        checked["columns"] += cols.size
        return e_c, lt_c

    monkeypatch.setattr(SettleWindows, "_tighten", checked_tighten)
    monkeypatch.setattr(SettleWindows, "_gather", checked_gather)
    for doc in _plans():
        result = simulate(CandidateTable.from_compiled(ica_map(parse_plan(doc))), SimConfig(seed=2, delay=0.005, jitter=0.005))
        assert result.completed
    # the two-arm plan's first update gathers some 15,000 of 31,464 columns
    assert checked["tighten"] > 100 and checked["moved"] > 10 and checked["gather"] > 4 and checked["columns"] > 15_000


def _decided(doc: dict[str, Any]) -> Any:
    result = simulate(CandidateTable.from_compiled(ica_map(parse_plan(doc))), SimConfig(seed=3, delay=0.005, jitter=0.005))
    return result.completed, result.reason, sorted(result.logs.items()), sorted(result.stats.items())


def test_without_the_kernels_runs_decide_alike(monkeypatch: pytest.MonkeyPatch) -> None:
    doc = _plans()[0]
    compiled = _decided(doc)
    monkeypatch.setattr(kernels, "tighten_row", None)
    monkeypatch.setattr(kernels, "gather_columns", None)
    assert _decided(doc) == compiled and compiled[0]
