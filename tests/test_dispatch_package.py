"""The dispatch package is laid out as its docstrings say: one room per idea, each with ``__all__``
and a docstring, the public names where they were, imports that go one way, and parts that are
composed (each holds the parts it reads), not stacked by inheritance."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
from pathlib import Path

import numpy as np
import pytest
import yaml

from chaski_core import dispatch, ica_map, parse_plan
from chaski_core.dispatch import Output
from chaski_core.errors import ChaskiError
from chaski_core.protocol import Claim

PACKAGE = Path(dispatch.__file__).resolve().parent
ROOT = PACKAGE.parents[2]
#: the rooms in the order they build on one another: each may import only rooms before it
ROOMS = (
    "common",
    "slices",
    "kernels",
    "paths",
    "slots",
    "table",
    "state",
    "settle",
    "promises",
    "claims",
    "policy",
    "dispatcher",
    "grow",
)
#: the parts a Dispatcher composes, by room, with the parts (by the Dispatcher's names) each is given
PARTS = {
    "state": ("ExecutionState", ("table", "config")),
    "settle": ("SettleWindows", ("state",)),
    "promises": ("RobotPromises", ("state", "windows")),
    "claims": ("ClaimRules", ("state", "promises")),
    "policy": ("ClaimChoice", ("state", "windows", "promises", "claims")),
}


def test_public_names_are_unchanged() -> None:
    from chaski_core.dispatch import TIME_EPS, CandidateTable, Dispatcher, DispatchStats, Option, Output, keep_most_candidates

    assert {
        "CandidateTable",
        "Dispatcher",
        "DispatchConfig",
        "Option",
        "Policy",
        "Output",
        "DispatchStats",
        "keep_most_candidates",
        "TIME_EPS",
    } <= set(dispatch.__all__)
    assert TIME_EPS == 1e-6 and callable(keep_most_candidates)
    assert all(isinstance(c, type) for c in (CandidateTable, DispatchStats, Dispatcher, Option, Output))


def test_every_module_has_a_docstring_and_all_of_its_names() -> None:
    found = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__")
    assert found == sorted(ROOMS)
    for room in ROOMS:
        mod = importlib.import_module(f"chaski_core.dispatch.{room}")
        assert mod.__doc__ and len(mod.__doc__.split()) >= 12, room
        for name in mod.__all__:
            assert hasattr(mod, name), (room, name)


def _room_imports(room: str) -> set[str]:
    """The rooms ``room`` imports, read from its source (``if TYPE_CHECKING:`` blocks included)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse((PACKAGE / f"{room}.py").read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module is None:  # from . import x
                found |= {a.name for a in node.names}
            else:
                found.add(node.module.split(".")[0])
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("chaski_core.dispatch."):
            found.add(node.module.split(".")[2])  # type: ignore[union-attr]
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[2] for a in node.names if a.name.startswith("chaski_core.dispatch.")}
    return found & set(ROOMS)


def test_the_rooms_import_one_way_with_no_cycle() -> None:
    graph = {room: _room_imports(room) for room in ROOMS}
    assert graph["common"] == set() and graph["table"] == {"common", "kernels", "paths", "slots"}
    assert graph["slots"] == {"common", "kernels"}  # the record slots: no part of the dispatcher
    assert graph["kernels"] == {"common"}  # the compiled loops alone: no part of the dispatcher
    assert graph["slices"] == {"common"}  # the cut of a call's work: no part of the dispatcher
    assert graph["paths"] <= {"common", "kernels"}  # the distances: no part of the dispatcher either
    assert graph["dispatcher"] >= {"state", "settle", "promises", "claims", "policy"}  # it composes the parts
    for i, room in enumerate(ROOMS):
        assert graph[room] <= set(ROOMS[:i]), (room, graph[room] - set(ROOMS[:i]))
    # and no cycle, whatever the order above: Kahn's algorithm removes every room
    left = dict(graph)
    while left:
        free = [r for r, deps in left.items() if not deps & set(left)]
        assert free, f"an import cycle among {sorted(left)}"
        for r in free:
            del left[r]


def _classes() -> list[type]:
    out = []
    for room in ROOMS:
        mod = importlib.import_module(f"chaski_core.dispatch.{room}")
        out += [c for _, c in inspect.getmembers(mod, inspect.isclass) if c.__module__ == mod.__name__]
    return out


def test_no_part_inherits_another_and_each_holds_the_parts_it_reads() -> None:
    ours = _classes()
    assert len(ours) >= 10
    for cls in ours:  # no class of the package builds on another class of the package
        inherited = [b for b in cls.__mro__[1:] if b.__module__.startswith("chaski_core.dispatch")]
        assert not inherited, (cls, inherited)
    for room, (name, given) in PARTS.items():
        cls = getattr(importlib.import_module(f"chaski_core.dispatch.{room}"), name)
        assert tuple(inspect.signature(cls).parameters) == given, name
    assert {"_moved", "_alive_changed"} & set(vars(dispatch.Dispatcher)) == set()


def test_the_dispatcher_is_small_and_composes_the_parts() -> None:
    tree = ast.parse((PACKAGE / "dispatcher.py").read_text())
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Dispatcher")
    assert len([n for n in cls.body if isinstance(n, ast.FunctionDef)]) <= 10
    table = _fig2_table()
    d = dispatch.Dispatcher(table, "left", settle=0.02)
    for attr, (name, given) in zip(("state", "windows", "promises", "claims", "choice"), PARTS.values(), strict=True):
        part = getattr(d, attr)
        assert type(part).__name__ == name, attr
        for ref in given:  # each part holds the very parts the dispatcher holds
            assert getattr(part, ref) is (table if ref == "table" else getattr(d, ref)), (attr, ref)
    # the public names read through to the parts, and cannot be set past them
    assert d.table is d.state.table and d.promises.running is None and d.settle == 0.02 and d.agent == "left"
    with pytest.raises(AttributeError):
        d.failure = "x"


def test_the_config_is_one_frozen_value_checked_once() -> None:
    config = dispatch.DispatchConfig("left", settle=0.02)
    assert (config.heartbeat, config.loss_timeout, config.reroot) == (0.5, 2.0, 0.25)
    assert config.policy is dispatch.keep_most_candidates
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.settle = 0.1  # type: ignore[misc]
    for bad in ({"settle": 1e-5}, {"heartbeat": 0.0}, {"heartbeat": 2.0, "loss_timeout": 2.0}):
        with pytest.raises(ChaskiError, match="need settle"):
            dispatch.DispatchConfig("left", **bad)  # type: ignore[arg-type]
    with pytest.raises(ChaskiError, match="not in the plan's agents"):
        dispatch.Dispatcher(_fig2_table(), "nobody")
    d = dispatch.Dispatcher(_fig2_table(), "left", settle=0.02)
    assert d.windows.settle == d.promises.settle == d.claims.settle == d.choice.settle == 0.02
    assert d.config == dispatch.DispatchConfig("left", settle=0.02)


def _fig2_table() -> dispatch.CandidateTable:
    doc = yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text())
    return dispatch.CandidateTable.from_compiled(ica_map(parse_plan(doc)))


def test_a_move_onto_the_live_candidates_reaches_every_part_that_keeps_columns() -> None:
    # the state tells the parts of a move through its listener list: the D-aware windows, the
    # promises' distances and their witnesses come out as the same columns of what they were
    table = _fig2_table()
    d = dispatch.Dispatcher(table, "left", settle=0.02, reroot=1.0)
    d.start(-1.0)
    d.on_message(Claim("right", table.plan_hash, 1, 0.0, (table.events[table.epoch],), ("right",)), -0.5)
    d.tick(0.0)
    assert d.executed[table.epoch] and d.table is table
    # start one of left's activities as a granted claim would, so that a robot holds a promise
    o = next(o for o in d.options(0.0) if any(table.is_start[x] for x in o.events))
    perfs = [table.rank[p] for p in o.performers]
    d.claims._execute(list(o.events), perfs, o.time, d.grantable(list(o.events), perfs, o.time), Output())
    (act,) = d.promises.finish
    d.state._maybe_reroot()  # a move the execution made due is made (as by the next call with no claims)
    e0, lt0, doomed0 = (a.copy() for a in d.d_bounds())
    rows = list(range(table.n))  # a promise's distances read by rows (``paths.Dist``): all of them
    to0 = d.promises._pdist[act].to[rows]
    before, moves = d.table, d.stats.reroots  # (the start may have moved it already: reroot=1.0)
    keep = d.alive.copy()
    keep[np.flatnonzero(keep)[::2]] = False  # drop every other live candidate
    cols = np.flatnonzero(keep)
    w_all = d.promises._witnesses().copy()  # cached until the state says it changed
    d.state._set_alive(keep, "dropped by the test")
    w0 = d.promises._witnesses().copy()  # found anew after the drop (``on_alive``), cached again
    assert np.array_equal(w0, w_all & keep) and w0.any()
    d.state._maybe_reroot()
    assert d.table is not before and d.table.K == cols.size < before.K and d.stats.reroots == moves + 1
    e1, lt1, doomed1 = d.d_bounds()
    assert np.array_equal(e1, e0[:, cols]) and np.array_equal(lt1, lt0[:, cols])
    assert np.array_equal(doomed1, doomed0[cols])
    assert np.array_equal(d.promises._pdist[act].to[rows], to0[:, cols])
    assert np.array_equal(d.promises._witnesses(), w0[cols])


def test_no_room_imports_rclpy() -> None:
    for path in PACKAGE.glob("*.py"):
        text = path.read_text()
        assert "import rclpy" not in text and "from rclpy" not in text, path
