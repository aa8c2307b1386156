"""The candidate table cut to the live candidates (``CandidateTable.restrict``) is laid out exactly as
the trie of those candidates alone would be: the cut renumbers what the whole table has instead of
walking the trie again, and must agree with ``_layout`` run from scratch, array for array."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.bench import random_plan
from chaski_core.dispatch import CandidateTable
from chaski_core.families import generate

ROOT = Path(__file__).resolve().parent.parent
DOCS: dict[str, dict[str, Any]] = {
    "fig2": yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text()),
    "paper-style": generate("paper", 1),
    "random-10": random_plan(10, 2, 3),
}


def _from_scratch(t: CandidateTable, keep: np.ndarray) -> tuple[CandidateTable, np.ndarray, np.ndarray]:
    """The table of the candidates ``keep``, laid out by ``_layout`` from the cut trie (the reference)."""
    ks = np.flatnonzero(keep)
    on = np.zeros(t.N + 1, dtype=bool)
    cur = t.cand_node[ks]
    for _ in range(t.depth + 1):
        on[cur] = True
        cur = t.parent[cur]
    on[t.N] = False
    old = np.flatnonzero(on)
    new_id = np.full(t.N + 1, -1, dtype=np.int64)
    new_id[old] = np.arange(len(old))
    own, u, v, w = t._edges
    sel = on[own]
    sub = copy.copy(t)
    sub.K = len(ks)
    sub.prev = t.prev[:, ks]  # per candidate, as ``restrict`` cuts it
    parent = np.where(t.parent[old] == t.N, -1, new_id[t.parent[old]])
    sub._layout(parent, new_id[own[sel]], u[sel], v[sel], w[sel], new_id[t.cand_node[ks]])
    ub_from = np.empty(sub.n_ub, dtype=np.int64)
    ub_from[sub._ub_slot_e] = t._ub_slot_e[sel]
    lb_from = np.empty(sub.n_lb, dtype=np.int64)
    lb_from[sub._lb_slot_e] = t._lb_slot_e[sel]
    return sub, ub_from, lb_from


def _same(a: Any, b: Any, where: str) -> None:
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b), where
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


def _same_layout(cut: CandidateTable, ref: CandidateTable) -> None:
    for name in (
        "K",
        "N",
        "depth",
        "n_ub",
        "n_lb",
        "parent",
        "cand_node",
        "lo",
        "hi",
        "_edges",
        "pred",
        "touches",
        "lb_touch",
        "ub_touch",
        "readers",
    ):
        _same(getattr(cut, name), getattr(ref, name), name)
    for name in ("_ub_slot_e", "_lb_slot_e", "_node_depth"):
        _same(getattr(cut, name), getattr(ref, name), name)
    for side in ("out", "inc"):
        for name in ("order", "ptr", "owner", "other", "w", "slot"):
            _same(getattr(getattr(cut, side), name), getattr(getattr(ref, side), name), f"{side}.{name}")
    for side in ("ub_of", "lb_of"):
        for x, (b, r) in enumerate(zip(getattr(cut, side), getattr(ref, side), strict=True)):
            _same((b.a, b.b, b.levels, b.cand), (r.a, r.b, r.levels, r.cand), f"{side}[{x}]")


@pytest.mark.parametrize("name", sorted(DOCS))
def test_a_cut_table_is_laid_out_as_its_candidates_alone_would_be(name: str) -> None:
    table = CandidateTable.from_compiled(ica_map(parse_plan(DOCS[name])))
    rng = np.random.default_rng(7)
    for share in (0.9, 0.5, 0.1, 0.0):
        keep = rng.random(table.K) < share
        keep[rng.integers(table.K)] = True  # at least one candidate
        sub, ub_from, lb_from = table.restrict(keep)
        ref, ref_ub, ref_lb = _from_scratch(table, keep)
        _same_layout(sub, ref)
        _same(ub_from, ref_ub, "ub_from")
        _same(lb_from, ref_lb, "lb_from")
        # and a cut of the cut, as a dispatcher that re-roots twice makes
        again = rng.random(sub.K) < 0.5
        again[0] = True
        _same_layout(sub.restrict(again)[0], _from_scratch(ref, again)[0])
