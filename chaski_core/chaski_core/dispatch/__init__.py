"""FAST-MAP-DISPATCH: one dispatcher per agent over its own copy of S and L(T, C).

Shah, Conrad & Williams (ICAPS 2009), Figures 7-8. Each dispatcher is a pure state machine:
time and messages come in, messages to broadcast and robot commands go out; it never reads a
clock, sleeps or spawns a thread, so the ROS node, the simulation and the benchmarks share it.

Layout: one room per idea, each importing only those before it: ``common`` (``DispatchConfig``,
``Option``, ``Policy``, ``Output``), ``slices`` (a call's work cut into bounded steps), ``kernels`` (the compiled inner loops, each the twin of a
numpy reference kept in the room that uses it), ``paths`` (the promises' distances, ``Edges``,
the claim stacks held as its rows), ``slots`` (the record slots and their folds, ``SlotBounds``),
``table`` (``CandidateTable``), ``state`` (``ExecutionState``), ``settle`` (``SettleWindows``),
``promises`` (``RobotPromises``), ``claims`` (``ClaimRules``), ``policy`` (``ClaimChoice``) and
``dispatcher`` (``Dispatcher``, which composes them); after them ``grow`` (``GrowingDispatcher``:
drawn candidates topped up after executions, by handing over to a successor on a larger table,
every agent alike; imported from its room). Each part holds its own state and the parts
it reads; none inherits another. The state moves itself onto the live candidates and tells the
parts that keep per-candidate state (``on_move``, ``on_alive``).

A *candidate* is a feasible (task assignment T_i, synchronization y) pair, a leaf of the
compiled record trie. Every candidate's dispatchable network is S tightened by the records on
its path; the bounds that executions propagate are kept in one vector for S and one slot per
(event, trie node), and folded along the paths on demand, so an execution costs O(n) plus the
record edges incident to the executed event, never a pass over every candidate's network.

Enablement. An event waits for every event its candidate network orders at or before it (an
edge of weight <= 0; a robot's activity end can never be forced to happen "now"); an
activity start also waits for the end of the agent's previous activity in y. Events that a
candidate forces to one instant (a hand-over) execute together, as one group.

Claims (the rule every agent applies to the same claims, so all end with the same history).
An agent that wants to execute a group at time t broadcasts a claim at least D (the settle
interval) before t. Assumption: clocks agree and every message reaches every live agent in
less than D. Then at time t each agent holds every claim for times <= t, and resolves them in
the order (time, loss claims first, larger score first, the claimer's rank in the plan's
agent list, the events): a claim is granted iff, given everything granted before it, some
candidate allows it (agents, enablement, windows, simultaneity, no deadline already missed)
and it keeps every promise made to a running robot (below).
A granted claim is an execution, applied by every agent at once; the performer also
broadcasts an Execution message, which peers apply exactly once if they missed the claim.

Agent loss. A peer silent for longer than the timeout is claimed lost (a LossClaim, resolved
like any claim); every candidate that needs it for unexecuted work is dropped. Loss claims can
cross (two agents stalled together each find the other silent): the first in the common order
stands, a later claim by the agent it declared lost is void, and that agent, hearing itself
declared lost, stops (``Dispatcher.declared_lost``). So the team goes on as one, without it.
A loss claim for T is void as well where the agent it names executed an event in (T - D, T):
that work was claimed after the loss claim was made, so the agent was not silent, only its
message late (two machines resumed a few milliseconds apart; ``refuting_execution``).

Policy. Each agent executes as early as the windows allow; among several groups it could claim
now, the policy picks one (default: the one that keeps the most candidates alive). Its robot does
one thing at a time, so while a claim of its own that starts an activity is pending it claims no
other start; a pending claim for an event executed since, which every agent will reject, holds
nothing back.

D-aware windows (no dead ends from the settle interval). Every claim needs D of notice, so an
event that waits for an event of another claim comes at least D after it; only an event that
rides along in the same claim (same group, a free event, an instantaneous start) costs nothing;
a free event the candidate forces to one instant with an activity's event comes in that event's
claim, so what it waits for costs D as that event's waits do.
Each candidate's windows are propagated over its whole network with every such precedence
tightened to D (``d_bounds``, transitively, not one step), from the executed events on (an event
waiting for one that executed at t comes at t + D at the soonest). The precedences are exactly those
enablement waits for: edges of weight <= 0, and an activity start after the end of its agent's
previous activity in y, even where the network implies that order instead of holding it as an
edge. A candidate whose D-aware windows cross is *doomed*: no sequence of claims can finish it.
Options, scores and robot finish windows use only D-aware windows of candidates that are not
doomed, and a group whose every candidate needs it claimed now (the next claim round would be
past its D-aware deadline) is claimed first. Urgent groups have no round left to lose a race
in, so every agent takes its part of one schedule, the first witness in the table's order (all
hold the same witnesses): of several urgent groups it claims the one that schedule gives it, and
an urgent group that schedule gives another agent now, which that agent sees as urgent too, it
leaves to that agent (``_theirs_now``) rather than race it for the same event. The same holds in a
round that is some live candidate's last (``_pressed``): every agent claims its part of the first
witness first and nothing that witness does not allow at its time, but an urgent option where
that witness needs nothing of it now, unless the option holds back its part of the witness (an
event the witness gives it, due before this claim is settled and another could land:
``_holds_back``), or no candidate allows it beside the events the witness has peers claim at this
round, its last too (``_against_last_round``: granted first, it would take the witness away for a
schedule whose part of those peers nobody claims). An option's support is what the grant rule would find (``batch_mask``, whole
groups included), among the witnesses not doomed. A granted claim carries every milestone it
completes (``_ride_along``, decided alike by every agent at resolution), so a milestone costs
no claim of its own, as the D-aware windows count. ``start`` fails at once, naming the largest
settle interval that would work, if every candidate is doomed before the epoch.

Promises to running robots (``_promise_steps``, ``grantable``). Starting X at s commands its robot
"be done within [lo, hi]"; every agent computes that window from the same history, so each
knows what every running robot was promised (``RobotPromises.finish``); it never changes while X runs.
The robot may be done at any f in [lo, hi]; X's end is then claimed at f + D, or up to f + 2D
at a hand-over, where the partner's Ready is still on its way: at tau_X in [lo + D, hi + lag].
A *witness* is a live candidate, not doomed, whose D-aware window of each running end x_j holds
[lo_j + D, hi_j + lag_j] (up to the end's own D-aware earliest time, first_j = max(lo_j + D, its
earliest): a hand-over's end is never claimed sooner, however soon its robot is done), and in which,
for each two running ends of different claims, hi_j + lag_j - first_i <= dist(x_i, x_j) (distances
in its D-tightened network, ``_dist``).
Invariant: after every granted claim some witness exists. Grant rule: a claim (E, tau) is
granted iff some candidate allows it and one of those is a witness for the promises not ended
by E with E fixed at tau: tau inside its D-aware windows of E, tau + dist(e, x_j) >= hi_j + lag_j
and tau - dist(x_j, e) <= first_j for every e in E and running x_j, and, if E starts an
activity, a non-empty window left for that robot; the options an agent considers (and scores)
are filtered by the same test (``_room``), so it makes no claim it expects to be rejected.
Proof sketch. Fixing E at tau changes the bounds of a pending event only along paths through E
(paths through events executed before are in the D-aware bounds already), so the test is the
witness condition on the state after the claim: a granted claim keeps a witness. A start
chooses its promise among the candidates the test found, which become its witnesses (the
window itself is chosen among those that need no event in (now, now + D), where there are some:
only a claim in flight could give one such a time, and it may not exist, ``_out_of_reach``); an end
only drops a promise, and the witnesses of the others stay. By the decomposability of minimal
STNs (a partial assignment that satisfies every pairwise bound extends to a whole schedule),
the unary and pairwise conditions make every joint finish of the running robots inside their
windows extend to a schedule of the witness's D-tightened network, hence (A2) to a sequence of
claims: no finish time in a promised window is a dead end. A robot done at f claims its end at
f + D, and the witness allows exactly that. One more case: a pending event y the end waits for
(another agent's start, say) is claimed before the finish is known, so one time for y must suit
every finish: the promise is narrowed until [hi + lag - dist(y, x), lo + D + dist(x, y)] meets
y's D-aware window from the soonest a claim can give y (now + D, or now where a claim of this
instant holds it; ``_before_the_end``), and the claim test then holds y to that interval. Such
a y comes before x by a path over the pending events or by its D-aware window alone (its latest
time before x's soonest claim). Where such a y starts an activity, that activity's robot gets its
window at y, before the finish is known too, so its end is held to one time that suits every
finish as well (from y's soonest plus the shortest duration and D): else no window would be left
for that robot, and y never granted. So is the end of an activity started in the same claim as X
whose promise is made after X's. This is a sufficient test, one event at a time, not a check of
dynamic controllability: several such events are not checked jointly.
Assumptions: (A1) the settle assumption above, so all agents resolve the same claims in the same
order; (A2) the D-aware model is exact for a candidate that is not doomed: every precedence that
costs a claim costs D and no more, and a milestone rides in its last predecessor's claim; (A3)
robots are done inside their windows. A
claim missed (outside A1) and applied from the performer's Execution may leave no witness:
then the test is off and the run goes on as best it can (logged).
"""

from .claims import refuting_execution
from .common import TIME_EPS, DispatchConfig, DispatchStats, Option, Output, Policy, keep_most_candidates
from .dispatcher import Dispatcher, at_once
from .table import CandidateTable

__all__ = [
    "CandidateTable",
    "Dispatcher",
    "at_once",
    "refuting_execution",
    "DispatchConfig",
    "Option",
    "Policy",
    "Output",
    "DispatchStats",
    "keep_most_candidates",
    "TIME_EPS",
]
