"""The dispatch package is laid out as its docstrings say: one room per idea, each with ``__all__``
and a docstring, the public names where they were, and no middleware."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

from chaski_core import dispatch

PACKAGE = Path(dispatch.__file__).resolve().parent
ROOMS = ("common", "paths", "table", "state", "settle", "promises", "claims", "policy", "dispatcher")


def test_public_names_are_unchanged() -> None:
    from chaski_core.dispatch import TIME_EPS, CandidateTable, Dispatcher, DispatchStats, Option, Output, keep_most_candidates

    assert {
        "CandidateTable",
        "Dispatcher",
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


def test_layers_build_on_one_another_and_the_dispatcher_is_small() -> None:
    from chaski_core.dispatch.claims import ClaimRules
    from chaski_core.dispatch.policy import ClaimChoice
    from chaski_core.dispatch.promises import RobotPromises
    from chaski_core.dispatch.settle import SettleAware
    from chaski_core.dispatch.state import ExecutionState

    chain = [dispatch.Dispatcher, ClaimChoice, ClaimRules, RobotPromises, SettleAware, ExecutionState, object]
    assert list(dispatch.Dispatcher.__mro__) == chain
    tree = ast.parse((PACKAGE / "dispatcher.py").read_text())
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Dispatcher")
    assert len([n for n in cls.body if isinstance(n, ast.FunctionDef)]) <= 8


def test_no_room_imports_rclpy() -> None:
    for path in PACKAGE.glob("*.py"):
        text = path.read_text()
        assert "import rclpy" not in text and "from rclpy" not in text, path
