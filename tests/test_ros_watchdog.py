"""The run's bound (``chaski_ros.watchdog``): the plan's horizon by hand, and the two limits at
their edges. No ROS needed: the rule is pure; the launch test drives it over DDS."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from chaski_core.plan import load_plan
from chaski_ros.watchdog import Watchdog, horizon

ROOT = Path(__file__).resolve().parent.parent
TWO_ARM = ROOT / "plans" / "barrett_two_arm.yaml"


def test_horizon_of_the_two_arm_plan_by_hand() -> None:
    # the longest option of each activity, one after another: 4 x 13 (locations, the farther
    # arm), 6 + 6 (striped picks), 4 x 7 (hand-overs) = 92 s, more than the 60 s bound from s to e
    assert horizon(load_plan(TWO_ARM)) == pytest.approx(92.0)


def test_the_tighter_constraint_bound_wins_when_it_is_larger(tmp_path: Path) -> None:
    doc = TWO_ARM.read_text().replace("max: 60}", "max: 200}")
    plan = tmp_path / "p.yaml"
    plan.write_text(doc)
    assert horizon(load_plan(plan)) == pytest.approx(200.0)


def test_epoch_limit_is_settle_plus_loss_timeout() -> None:
    w = Watchdog.of(load_plan(TWO_ARM), settle=0.5, loss_timeout=10.0)
    assert w.epoch_by == pytest.approx(10.5)
    assert w.check(10.5, set(), 22, dispatching=True) is None
    why = w.check(10.51, set(), 22, dispatching=True)
    assert why is not None and "epoch 's'" in why
    # once the epoch is executed, or for an observer, only the horizon counts
    assert w.check(50.0, {"s"}, 22, dispatching=True) is None
    assert w.check(50.0, set(), 22, dispatching=False) is None


def test_horizon_limit_has_a_margin_and_names_what_is_left() -> None:
    w = Watchdog.of(load_plan(TWO_ARM), settle=0.5, loss_timeout=10.0)
    assert w.over_by == pytest.approx(92.0 + 1.0 + 10.0)
    executed = {"s", "loc1.start"}
    assert w.check(103.0, executed, 22, dispatching=True) is None
    why = w.check(103.01, executed, 22, dispatching=False)
    assert why is not None and "20 of 22 events not executed" in why
