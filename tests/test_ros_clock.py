"""The clock process's sim time (``chaski_ros.clock.SimClock``): rate x wall time, a stall a pause."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("rclpy")

from chaski_ros.clock import SimClock


@given(
    st.floats(0.1, 20.0),
    st.lists(st.floats(0.0, 3.0), min_size=1, max_size=50),
)
def test_sim_time_never_steps_more_than_rate_times_the_cap(rate: float, gaps: list[float]) -> None:
    cap = 0.05
    c = SimClock(rate, start=1.0, max_step=cap, wall=100.0)
    wall, sim = 100.0, 1.0
    for g in gaps:
        wall += g
        new = c.advance(wall)
        assert sim <= new <= sim + rate * cap + 1e-9
        # time runs at the rate while ticks come on time; a late tick's excess is paused
        assert new - sim == pytest.approx(rate * min(g, cap), abs=1e-9)
        sim = new
    assert c.paused == pytest.approx(sum(max(0.0, g - cap) for g in gaps), abs=1e-9)


def test_on_time_ticks_run_at_the_rate() -> None:
    c = SimClock(2.0, start=1.0, max_step=0.05, wall=0.0)
    for k in range(1, 1001):
        c.advance(k * 0.01)
    assert c.advance(10.0) == pytest.approx(1.0 + 2.0 * 10.0) and c.paused == 0.0
