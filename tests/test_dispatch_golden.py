"""The dispatcher decides exactly as it did when ``tests/data/dispatch_golden.json`` was recorded.

A few hundred seeded simulated runs (the families' plans, Fig. 2, under three networks and the
robot timings) are replayed; every call of every dispatcher is recorded (its kind, the time, the
messages and robot commands it returned, its wake-up) together with the final logs and stats,
and the stream's SHA-256 must equal the recorded one. It guards refactorings (the split of
``chaski_core.dispatch`` into a package) that must not change behaviour. Re-record only for an
intended change of behaviour:

    .venv/bin/python tests/test_dispatch_golden.py --record            # the stored plans
    .venv/bin/python tests/test_dispatch_golden.py --record --fresh    # plans generated anew
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from outermost import OutermostCalls

from chaski_core import ica_map, parse_plan
from chaski_core import sim as sim_module
from chaski_core.dispatch import CandidateTable, Output
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).resolve().parent / "data" / "dispatch_golden.json"
NETS = ((0.0, 0.0, 0.0), (0.005, 0.005, 0.0), (0.01, 0.02, 0.3))
TIMINGS = ("uniform", "low", "high", "ends")


def _plans() -> dict[str, dict[str, Any]]:
    from chaski_core.families import FAMILIES, generate

    docs: dict[str, dict[str, Any]] = {"fig2": yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text())}
    for family in FAMILIES:
        for seed in range(6):
            doc = generate(family, seed)
            docs[doc["name"]] = doc
    return docs


def _runs(names: list[str]) -> list[dict[str, Any]]:
    runs = []
    for i, name in enumerate(names):
        for j, (delay, jitter, dup) in enumerate(NETS):
            timing = TIMINGS[(i + j) % len(TIMINGS)]
            for seed in (1, 2, 3):
                runs.append({"plan": name, "seed": seed, "delay": delay, "jitter": jitter, "duplicate": dup, "timing": timing})
    return runs


class _Recorder(OutermostCalls):
    """Wraps every dispatcher ``simulate`` makes, feeding what each call returned into one hash.

    Only the calls ``simulate`` makes count (not those a call makes of the others, as
    ``on_message`` calls ``tick``). A call that leaves work (``wake_at`` at its own time,
    ``chaski_core.dispatch.slices``) and the calls that go on with it at once count as one: their
    messages and commands in order, the last one's wake-up. So the digest is what one long call
    would have returned, however the work is cut into calls."""

    def __init__(self) -> None:
        super().__init__(self._record)
        self.h = hashlib.sha256()
        self.held: dict[str, tuple[str, float, list[Any], list[Any]]] = {}

    def _record(self, agent: str, name: str, args: tuple[Any, ...], out: Output) -> None:
        now = args[-1]
        first, at, messages, commands = self.held.pop(agent, (name, now, [], []))
        messages, commands = messages + out.messages, commands + out.commands
        if out.wake_at is not None and out.wake_at <= now:
            self.held[agent] = (first, at, messages, commands)
        else:
            self.h.update(repr((agent, first, at, messages, commands, out.wake_at)).encode())


def digest(table: CandidateTable, run: dict[str, Any]) -> str:
    rec = _Recorder()
    original = sim_module.Dispatcher
    sim_module.Dispatcher = rec.factory  # type: ignore[misc,assignment]
    try:
        cfg = SimConfig(
            seed=run["seed"], delay=run["delay"], jitter=run["jitter"], duplicate=run["duplicate"], robot_timing=run["timing"]
        )
        result = simulate(table, cfg)
    finally:
        sim_module.Dispatcher = original  # type: ignore[misc]
    rec.h.update(repr((result.completed, result.reason, sorted(result.logs.items()), sorted(result.stats.items()))).encode())
    return rec.h.hexdigest()[:24]


def _tables(plans: dict[str, dict[str, Any]]) -> dict[str, CandidateTable]:
    return {name: CandidateTable.from_compiled(ica_map(parse_plan(doc))) for name, doc in plans.items()}


def record(fresh: bool = False) -> None:
    """Record the digests over the plans stored in the file (their generators may have changed since),
    or over freshly generated plans with ``fresh`` (or when there is no file yet)."""
    plans = _plans() if fresh or not GOLDEN.exists() else _load()["plans"]
    tables = _tables(plans)
    runs = _runs(sorted(plans))
    for run in runs:
        run["digest"] = digest(tables[run["plan"]], run)
    GOLDEN.write_text(json.dumps({"plans": plans, "runs": runs}, sort_keys=True, separators=(",", ":")) + "\n")
    print(f"recorded {len(runs)} runs over {len(plans)} plans into {GOLDEN}")


def _load() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(GOLDEN.read_text())
    return data


def test_golden_file_covers_a_few_hundred_runs_of_varied_plans() -> None:
    data = _load()
    assert len(data["runs"]) >= 200
    assert {r["timing"] for r in data["runs"]} == set(TIMINGS)
    assert {(r["delay"], r["jitter"], r["duplicate"]) for r in data["runs"]} == set(NETS)
    assert len({p.split("-")[0] for p in data["plans"]}) >= 6  # every family and Fig. 2


def test_every_recorded_run_decides_exactly_as_recorded() -> None:
    data = _load()
    tables = _tables(data["plans"])
    changed = [r for r in data["runs"] if digest(tables[r["plan"]], r) != r["digest"]]
    assert not changed, f"{len(changed)} of {len(data['runs'])} runs changed, e.g. {changed[:3]}"


if __name__ == "__main__":
    if sys.argv[1:2] == ["--record"] and set(sys.argv[2:]) <= {"--fresh"}:
        record(fresh="--fresh" in sys.argv[2:])
    else:
        sys.exit(pytest.main([__file__, "-q"]))
