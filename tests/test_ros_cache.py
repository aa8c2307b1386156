"""The agents' table cache (chaski_ros.cache): the full table and tables of drawn candidates, apart."""

from __future__ import annotations

from pathlib import Path

import pytest

from chaski_core.errors import ChaskiError
from chaski_core.plan import load_plan
from chaski_ros.cache import drawn_for, table_for

FIG2 = Path(__file__).resolve().parent.parent / "plans" / "paper_fig2.yaml"


def test_drawn_candidates_are_cached_under_their_number_apart_from_the_full_table(tmp_path: Path) -> None:
    plan = load_plan(FIG2)
    full, source = table_for(plan, tmp_path)
    assert full.K == 20 and source == "compiled"
    five, source = table_for(plan, tmp_path, candidates=5)
    assert five.K == 5 and source == "5 of 20 components drawn from the decision diagram"
    again, source = table_for(plan, tmp_path, candidates=5)
    assert source == "table cache" and again.K == 5 and again.plan_hash == full.plan_hash
    assert table_for(plan, tmp_path)[0].K == 20  # the full table is not the drawn one
    assert table_for(plan, tmp_path, candidates=7)[0].K == 7
    with pytest.raises(ChaskiError, match="no compiled file"):
        table_for(plan, tmp_path, compiled=str(tmp_path / "x.json"), candidates=5)
    with pytest.raises(ChaskiError, match="positive"):
        table_for(plan, tmp_path, candidates=-1)


def test_drawn_candidates_come_with_the_components_they_were_laid_out_from(tmp_path: Path) -> None:
    plan = load_plan(FIG2)
    table, comps, source = drawn_for(plan, tmp_path, 6)
    assert source == "6 of 20 components drawn from the decision diagram" and len(comps.components) == table.K == 6
    # the plan's own semantics: each column is the component of that assignment and those orders
    for k, comp in enumerate(comps.components):
        assert table.assignments[int(table.cand_assign[k])] == comp.agents
        assert {g: list(s) for g, s in table.orders[k].items() if s} == {g: list(s) for g, s in comp.orders.items() if s}
    _, comps2, source = drawn_for(plan, tmp_path, 6)
    assert source == "table cache" and [c.agents for c in comps2.components] == [c.agents for c in comps.components]
    assert table_for(plan, tmp_path, candidates=6)[1] == "table cache"  # one cache entry for both
    with pytest.raises(ChaskiError, match="at least one"):
        drawn_for(plan, tmp_path, 0)
