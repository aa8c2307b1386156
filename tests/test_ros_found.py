"""Found by the ROS side (branch wt-ros), in chaski_core.dispatch, which is not this branch's to
change: each test here FAILS today and is marked xfail(strict=True), so the suite stays green while
the bug stands and turns red (XPASS) the day it is fixed; then drop the marker.

The epoch's claim time passed unclaimed: ``ClaimChoice._option`` returns no option for the epoch
once ``now + D > 0`` (policy.py, ``if t.epoch in members: if earliest > TIME_EPS: return None``),
and the epoch's window is unbounded before it executes, so neither ``_kill_overdue`` nor
``_next_deadline`` ever sees a deadline: with every peer heartbeating, the dispatcher waits
forever and never fails. Over DDS this was a launch at rate 4 (D = 0.5 s) that never ended
(the agents' wake-up for -D came more than D/2 late: their timer counted from before the call that
set it, fixed in the node). The node also ends such a run by its watchdog
(``chaski_ros.watchdog``); the dispatcher itself should fail with the reason.

Reproduce: ``chaski launch plans/paper_fig2.yaml --settle-ms 500 --start-lead 0.1`` (before the
watchdog: both agents dispatch with nothing executed until the launch's timeout), or this test.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from chaski_core import protocol as p
from chaski_core.compile import ica_map
from chaski_core.dispatch import CandidateTable, Dispatcher
from chaski_core.plan import load_plan

ROOT = Path(__file__).resolve().parent.parent
FIG2 = ROOT / "plans" / "paper_fig2.yaml"


@pytest.mark.xfail(strict=True, reason="dispatcher bug found by wt-ros: a missed epoch claim never fails")
def test_a_missed_epoch_claim_fails_the_dispatcher_instead_of_waiting_forever() -> None:
    plan = load_plan(FIG2)
    table = CandidateTable.from_compiled(ica_map(plan))
    D = 0.5
    d = Dispatcher(table, "left", settle=D, heartbeat=0.5, loss_timeout=2.0)
    d.start(-2.0)
    now = -D + 0.3  # the wake-up for -D came 0.3 s late: the epoch can no longer be claimed at 0
    while now < 1000.0 and not d.finished:
        d.tick(now)
        d.on_message(p.Heartbeat("right", table.plan_hash, now), now)  # the peer is alive throughout
        now += 0.25
    # every deadline of the plan (s to e within 60 s) is long gone: the dispatcher must have failed
    assert d.finished and d.failure is not None, "still waiting at plan time 1000 with nothing executed"
