"""The decision diagram's file (chaski-diagram/1): what is read back is the plan's components, and
a file that is not a whole, untouched diagram of a plan is refused with a message naming why."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import brute
import numpy as np
import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.compile import _hash
from chaski_core.diagram import DIAGRAM_FORMAT, decision_diagram, load_diagram
from chaski_core.errors import CompiledPlanError
from chaski_core.families import generate

ROOT = Path(__file__).resolve().parent.parent
FIG2 = ROOT / "plans" / "paper_fig2.yaml"


def _canon(agents: Mapping[str, str], orders: Mapping[str, Sequence[str]]) -> tuple[Any, ...]:
    return tuple(sorted(agents.items())), tuple(sorted((g, tuple(o)) for g, o in orders.items() if o))


def _docs() -> list[tuple[str, dict[str, Any]]]:
    out = [("fig2", yaml.safe_load(FIG2.read_text()))]
    for family in ("paper", "milestones", "three"):
        out.append((family, generate(family, 2)))
    return out


@pytest.mark.parametrize(("name", "doc"), _docs(), ids=[n for n, _ in _docs()])
def test_a_diagram_read_back_holds_the_plans_components(tmp_path: Path, name: str, doc: dict[str, Any]) -> None:
    plan = parse_plan(doc, name)
    path = tmp_path / "d.json"
    decision_diagram(plan).save(path)
    dg = load_diagram(path)
    truth = {_canon(a, o) for a, o in brute.feasible_components(doc)}
    paths = list(dg.paths())
    assert dg.components_feasible == len(paths) == len(truth)
    assert {_canon(*dg.decode(p)) for p in paths} == truth
    # and each path's network is the trie's for that component, as before the file
    trie = ica_map(plan)
    mine = {_canon(*dg.decode(p)): p for p in paths}
    for a in trie.assignments:
        for j, y in enumerate(a.syncs):
            i = trie.assignments.index(a)
            assert np.array_equal(dg.dispatchable(mine[_canon(a.agents, y.orders)]), trie.component_network(i, j))


def _rewrite(src: Path, dst: Path, edit: Callable[[dict[str, Any]], None]) -> Path:
    """``src``'s document edited, with its content hash made right again (a careful hand edit)."""
    doc = json.loads(src.read_text())
    doc.pop("content_hash")
    edit(doc)
    doc["content_hash"] = _hash(doc)
    dst.write_text(json.dumps(doc))
    return dst


def _set(key: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def edit(doc: dict[str, Any]) -> None:
        doc[key] = value

    return edit


def _arc(node: int, field: int, value: int) -> Callable[[dict[str, Any]], None]:
    def edit(doc: dict[str, Any]) -> None:
        doc["nodes"][node][0][field] = value

    return edit


def test_a_broken_or_edited_diagram_file_is_refused_with_its_reason(tmp_path: Path) -> None:
    good = tmp_path / "good.json"
    dg = decision_diagram(parse_plan(yaml.safe_load(FIG2.read_text()), "fig2"))
    dg.save(good)
    doc = json.loads(good.read_text())
    assert doc["format"] == DIAGRAM_FORMAT
    top = len(doc["nodes"]) - 1  # the root
    cases: list[tuple[Path, str]] = []
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text(good.read_text().replace('"components":20', '"components":21'))
    cases.append((corrupt, "content hash mismatch"))
    (tmp_path / "half.json").write_text(good.read_text()[:500])
    cases.append((tmp_path / "half.json", "cannot read"))
    cases.append((_rewrite(good, tmp_path / "v0.json", _set("format", "chaski-diagram/0")), "chaski-diagram/0"))
    cases.append((_rewrite(good, tmp_path / "count.json", _set("components", 21)), "the paths count 20"))
    cases.append((_rewrite(good, tmp_path / "order.json", lambda d: d["order"].reverse()), "search order"))
    cases.append((_rewrite(good, tmp_path / "agent.json", _arc(top, 0, 7)), "malformed"))
    cases.append((_rewrite(good, tmp_path / "up.json", _arc(1, 3, top)), "not to one before it"))
    cases.append((_rewrite(good, tmp_path / "flags.json", _arc(top, 2, 16)), "not 4 bits"))
    cases.append((_rewrite(good, tmp_path / "pos.json", _arc(top, 1, 3)), "after only 0 decisions"))
    cases.append((_rewrite(good, tmp_path / "early.json", _arc(top, 3, 0)), "terminal before the last"))
    cases.append((_rewrite(good, tmp_path / "root.json", _set("root", 0)), "root the last node"))

    def stray(d: dict[str, Any]) -> None:  # a node no path from the root reaches, just before the root
        d["nodes"].insert(top, [[0, 0, 0, 0]])
        d["root"] = top + 1

    cases.append((_rewrite(good, tmp_path / "stray.json", stray), "cannot be reached from the root"))
    for path, says in cases:
        with pytest.raises(CompiledPlanError, match=says) as err:
            load_diagram(path)
        assert str(path) in str(err.value)
    assert load_diagram(good).components_feasible == 20
