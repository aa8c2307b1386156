"""The agent node's pure rooms without ROS: the join and epoch agreement (``chaski_ros.join``) and
the restart path (``chaski_ros.rejoin``), driven by hand-made peer words and protocol messages."""

from __future__ import annotations

import itertools

from hypothesis import given
from hypothesis import strategies as st

from chaski_core import protocol as p
from chaski_ros.join import Join, JoinStep, PeerWord
from chaski_ros.rejoin import Observer, Rejoin, TeamEnd

AGENTS = frozenset({"a", "b", "c"})
LEAD = 1.5
S = 1_000_000_000


def _join(agent: str, timeout: float = 30.0) -> Join:
    return Join(agent, AGENTS, LEAD, timeout)


@given(st.lists(st.integers(1, 10**12), min_size=3, max_size=3, unique=True), st.permutations(["a", "b", "c"]))
def test_every_agent_computes_the_same_epoch_whatever_order_it_hears_in(stamps: list[int], order: list[str]) -> None:
    """Each agent stamps itself, hears the others' stamps in any order: one epoch, max + lead."""
    stamp = dict(zip(sorted(AGENTS), stamps, strict=True))
    epochs = set()
    for me in sorted(AGENTS):
        j = _join(me)
        for other in order:
            if other != me:
                j.heard(other, PeerWord("joining", 0, 0))
        step = j.step(stamp[me], lambda: True, 0.1)
        assert step.ready and step.epoch_ns is None  # the others have not stamped yet
        last = JoinStep()
        for other in order:
            if other != me:
                j.heard(other, PeerWord("ready", stamp[other], 0))
                last = j.step(stamp[me] + 7, lambda: True, 0.2)
        assert last.why == "every agent ready" and last.epoch_ns is not None
        epochs.add(last.epoch_ns)
    assert epochs == {max(stamps) + round(LEAD * S)}


def test_not_ready_before_every_peer_is_heard_and_matched() -> None:
    j = _join("a")
    j.heard("b", PeerWord("joining", 0, 0))
    assert j.step(5 * S, lambda: True, 0.1) == JoinStep()  # c not heard
    j.heard("c", PeerWord("joining", 0, 0))
    assert j.step(5 * S, lambda: False, 0.1) == JoinStep()  # topics not matched yet
    assert j.step(6 * S, lambda: True, 0.1).ready and j.ready_ns == 6 * S
    assert not j.step(7 * S, lambda: True, 0.1).ready  # stamped once


def test_join_timeout_starts_without_the_missing_agent() -> None:
    j = _join("a", timeout=2.0)
    j.heard("b", PeerWord("ready", 4 * S, 0))
    assert j.step(5 * S, lambda: True, 1.0) == JoinStep()
    step = j.step(6 * S, lambda: True, 2.5)
    # a never heard c, so it never stamped; at the timeout it stamps now and takes the maximum
    assert step.missing == ("c",) and step.why == "join timeout"
    assert step.epoch_ns == 6 * S + round(LEAD * S) and j.ready_ns == 6 * S


def test_join_timeout_with_no_peer_heard_gives_up_and_says_why() -> None:
    """Alone (the team not up, or over and gone): no epoch of its own making, no waiting forever."""
    j = _join("c", timeout=2.0)
    assert j.step(5 * S, lambda: True, 1.9) == JoinStep()
    step = j.step(6 * S, lambda: True, 2.1)
    assert step.epoch_ns is None and not step.ready
    assert "no peer (a, b) heard in 2 s" in step.gave_up
    j.heard("a", PeerWord("joining", 0, 0))  # one peer heard: the timeout starts without the other
    later = j.step(7 * S, lambda: True, 2.2)
    assert not later.gave_up and later.missing == ("b",) and later.epoch_ns == 7 * S + round(LEAD * S)


def test_two_epochs_in_one_team_are_a_conflict_named_by_the_peer() -> None:
    j = _join("a")
    assert j.epoch_conflict(9 * S) is None  # nobody heard
    j.heard("b", PeerWord("dispatching", 1 * S, 9 * S))
    j.heard("c", PeerWord("joining", 0, 0))  # no epoch yet: no conflict
    assert j.epoch_conflict(9 * S) is None
    j.heard("c", PeerWord("dispatching", 2 * S, 9 * S + 1))
    why = j.epoch_conflict(9 * S)
    assert why is not None and "c's at 9.000000001" in why and "ours at ROS time 9.000000000" in why


def test_a_fixed_epoch_is_adopted_the_earliest_first() -> None:
    j = _join("c")
    j.heard("a", PeerWord("dispatching", 1 * S, 9 * S))
    j.heard("b", PeerWord("dispatching", 1 * S, 8 * S))
    step = j.step(20 * S, lambda: False, 0.0)
    assert step == JoinStep(epoch_ns=8 * S, why="adopted from a peer") and j.ready_ns == 0


def _ex(event: str, time: float, agent: str = "a") -> p.Execution:
    return p.Execution(agent, "h", event, time, agent)


def test_a_restart_declared_lost_observes_at_once() -> None:
    r = Rejoin("c", settle=0.4)
    r.hold(_ex("s", 0.0), 1.0)
    r.hold(p.LossClaim("b", "h", 3, 6.0, "c"), 1.0)
    r.hold(p.LossClaim("a", "h", 3, 5.5, "c"), 1.0)
    r.hold(p.LossClaim("a", "h", 4, 5.0, "b"), 1.0)  # names another agent
    step = r.step(9.0, 2.0, lambda: True)
    assert step.observe is not None and "declared lost at 5.500 (claimed by a)" in step.observe


def test_a_loss_claim_its_own_work_refutes_does_not_make_a_restart_observe() -> None:
    """c executed x at 5.3, claimed after b's claim that c is lost at 5.5 was made (at 5.1, D =
    0.4): the team voided that claim (``refuting_execution``), so a restart of c does too; a's
    claim for 6.0 came after c last worked and stands."""
    r = Rejoin("c", settle=0.4)
    r.hold(p.Execution("c", "h", "x", 5.3, "c"), 1.0)
    r.hold(p.LossClaim("b", "h", 3, 5.5, "c"), 1.0)
    assert r.lost_claim() is None
    r.hold(p.LossClaim("a", "h", 3, 6.0, "c"), 1.0)
    step = r.step(9.0, 2.0, lambda: True)
    assert step.observe is not None and "declared lost at 6.000 (claimed by a)" in step.observe


def test_a_restart_resumes_after_the_peers_are_matched_and_2d_more() -> None:
    d = 0.4
    r = Rejoin("c", settle=d)
    assert not r.step(3.0, 10.0, lambda: False).resume  # not matched yet
    assert not r.step(3.1, 10.1, lambda: True).resume  # matched now: the waiting starts
    for plan_t, wall in [(3.1 + 2 * d - 0.01, 11.0), (3.1 + 2 * d + 0.01, 10.5)]:
        assert not r.step(plan_t, wall, lambda: True).resume  # too little plan time, then wall time
    assert r.step(3.1 + 2 * d + 0.01, 10.61, lambda: True).resume
    for m in [_ex("s", 0.0), _ex("x", 3.0), p.Claim("a", "h", 1, 3.5, ("y",), ("a",), 0.0), _ex("z", 3.4)]:
        r.hold(m, 11.0)
    history, recent = r.split(3.2)
    assert [m.event for m in history if isinstance(m, p.Execution)] == ["s", "x"]
    assert len(recent) == 2 and r.buffer == []


def test_an_observer_is_not_done_before_the_last_executions_arrive() -> None:
    """A peer's "done" status can overtake its last executions (another topic): the observer waits
    for as many events as the peers executed."""
    o = Observer(n_events=10)
    o.take_in({f"e{i}": (float(i), "a") for i in range(8)}, [])
    peers = [PeerWord("done", S, S, executed=10), PeerWord("done", S, S, executed=10)]
    assert not o.over(peers)
    assert o.heard(_ex("e8", 8.0)) and not o.heard(_ex("e8", 8.0))
    assert not o.over(peers)
    o.heard(_ex("e9", 9.0))
    assert o.over(peers) and o.over([])


def test_an_observer_of_a_failed_team_is_done_with_what_they_executed() -> None:
    o = Observer(n_events=10)
    held = [_ex(f"e{i}", float(i)) for i in range(4)]
    o.take_in({}, held)
    words = [PeerWord(s, S, S, executed=4) for s in ("failed", "stopped")]
    assert o.over(words)
    for combo in itertools.product(("failed", "dispatching"), repeat=2):
        if "dispatching" in combo:
            assert not o.over([PeerWord(s, S, S, executed=4) for s in combo])


def test_the_team_is_over_only_when_every_peer_says_so_and_the_allowance_counts_from_then() -> None:
    end = TeamEnd("c", AGENTS)
    done = PeerWord("done", S, S, executed=10)
    assert not end.over({"a": done}, 100.0)  # b not heard: it may still dispatch
    assert not end.over({"a": done, "b": PeerWord("dispatching", S, S)}, 101.0)
    assert not end.overdue(500.0, 30.0)  # never seen over
    failed = PeerWord("failed", S, S)
    assert not end.over({"a": failed, "b": PeerWord("stopped", S, S)}, 101.5)  # failed: joined as before
    assert end.over({"a": done, "b": failed}, 102.0)
    assert end.over({"a": done, "b": done}, 110.0) and end.since == 102.0  # first seen, kept
    assert not end.overdue(132.0, 30.0) and end.overdue(132.1, 30.0)
    assert not TeamEnd("a", frozenset({"a"})).over({}, 1.0)  # alone: no team to be over
