"""scripts/dispatch_stress.py: its reproduction commands reproduce, and failures are filed once per shape."""

from __future__ import annotations

import importlib.util
import re
import shlex
import sys
from pathlib import Path
from types import ModuleType

import pytest
import yaml

from chaski_core import ica_map, parse_plan
from chaski_core.cli import main as cli
from chaski_core.dispatch import CandidateTable
from chaski_core.families import generate
from chaski_core.sim import SimConfig, simulate

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def stress() -> ModuleType:
    spec = importlib.util.spec_from_file_location("dispatch_stress", ROOT / "scripts" / "dispatch_stress.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["dispatch_stress"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_filed_reproduction_runs_the_same_configuration(
    stress: ModuleType, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for timing, net, seed in (("high", "5+5ms", 1), ("uniform", "10+20ms+dup", 2), ("ends", "quiet", 3)):
        run = stress.Run("paper", 1, "", net, timing, seed, "failed", "X can no longer be executed in time: 1.5")
        run.plan = generate("paper", 1)["name"]
        assert stress.file_failures(tmp_path, [run], 1) == 1
        line = [ln for ln in (tmp_path / "INDEX.md").read_text().splitlines() if ln.startswith("- `")][-1]
        argv = shlex.split(re.search(r"`(.*)`", line).group(1))  # type: ignore[union-attr]
        path = Path(argv[2])
        doc = yaml.safe_load(path.read_text())
        assert doc == generate("paper", 1)
        capsys.readouterr()
        code = cli(argv[1:])
        out = capsys.readouterr().out.splitlines()[-1]
        _, delay, jitter, dup = next(n for n in stress.NETWORKS if n[0] == net)
        cfg = SimConfig(seed=seed, delay=delay, jitter=jitter, duplicate=dup, robot_timing=timing)
        direct = simulate(CandidateTable.from_compiled(ica_map(parse_plan(doc))), cfg)
        assert (code == 0) == (direct.completed and direct.agents_agree)
        assert out.startswith("completed" if direct.completed else f"FAILED: {direct.reason}")


def test_one_example_per_shape(stress: ModuleType, tmp_path: Path) -> None:
    runs = [
        stress.Run(
            "fig2",
            0,
            "paper-fig2-four-balls",
            "10+20ms+dup",
            "uniform",
            s,
            "failed",
            f"{e} can no longer be executed in time: {s}",
        )
        for s, e in ((1, "b"), (2, "c"), (3, "d"))
    ]
    assert stress.file_failures(tmp_path, runs, 1) == 1
    assert stress.file_failures(tmp_path, runs, 1) == 0  # already filed: INDEX.md remembers the shape
    assert stress.file_failures(tmp_path, runs, 2) == 1
    other = stress.Run(
        "fig2", 0, "paper-fig2-four-balls", "quiet", "uniform", 1, "failed", "b can no longer be executed in time: 1"
    )
    assert stress.file_failures(tmp_path, [other], 1) == 1  # a quiet network is a shape of its own
    assert (tmp_path / "paper_fig2.yaml").read_text() == yaml.safe_dump(
        yaml.safe_load((ROOT / "plans" / "paper_fig2.yaml").read_text()), sort_keys=False, default_flow_style=None
    )


def test_a_different_plan_of_the_same_name_gets_a_file_of_its_own(stress: ModuleType, tmp_path: Path) -> None:
    run = stress.Run(
        "paper", 2, generate("paper", 2)["name"], "quiet", "high", 1, "failed", "a can no longer be executed in time: 1"
    )
    (tmp_path / f"{run.plan}.yaml").write_text("an older plan of that name\n")
    assert stress.file_failures(tmp_path, [run], 1) == 1
    filed = re.search(r"simulate (\S+)", (tmp_path / "INDEX.md").read_text()).group(1)  # type: ignore[union-attr]
    assert Path(filed).name != f"{run.plan}.yaml"
    assert yaml.safe_load(Path(filed).read_text()) == generate("paper", 2)
    assert (tmp_path / f"{run.plan}.yaml").read_text() == "an older plan of that name\n"
