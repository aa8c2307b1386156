"""A peer's silence as the agent counts it (``chaski_ros.report.Silences``): wall and plan time side
by side, so a warning means a silence in the heartbeat's own unit at any rate."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("chaski_msgs_py.msg")

from chaski_ros.report import Silences


def test_a_heartbeat_period_at_half_speed_is_one_period_of_plan_time() -> None:
    s = Silences()
    assert s.heard("a", 10.0, 0.0) == (0.0, 0.0)  # the first word ends no silence
    wall, plan = s.heard("a", 11.02, 0.51)  # heartbeat 0.5 s of plan time at rate 0.5
    assert wall == pytest.approx(1.02) and plan == pytest.approx(0.51)
    assert s.heard("b", 11.5, 0.75) == (0.0, 0.0)  # kept per sender
    wall, plan = s.heard("a", 11.52, 3.0)  # a clock jump: little wall time, much plan time
    assert wall == pytest.approx(0.5) and plan == pytest.approx(2.49)
    assert s.longest == {"a": pytest.approx(1.02), "b": 0.0}
