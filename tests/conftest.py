"""Hypothesis profiles: 'ci' (the default) is derandomized, so every run checks the same examples;
'stress' draws fresh random ones each run: HYPOTHESIS_PROFILE=stress .venv/bin/pytest. And the
``propagations`` fixture: the events the execution states propagate, in order, while a test runs."""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, database=None, deadline=None, print_blob=True)
settings.register_profile("stress", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def propagations(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Every event ``ExecutionState._propagate`` is called on from here on (it still propagates)."""
    from chaski_core.dispatch.state import ExecutionState

    seen: list[int] = []
    inner = ExecutionState._propagate

    def counted(self: ExecutionState, x: int, time: float) -> None:
        seen.append(x)
        inner(self, x, time)

    monkeypatch.setattr(ExecutionState, "_propagate", counted)
    return seen
