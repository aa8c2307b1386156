format: chaski-plan/1
name: either-does-either
# Two agents, either may do any of the three activities, so each could finish the plan alone.
# a3 waits 3 s after a1 and a2 end: a stretch with no robot busy, where a paused machine
# (bench/mutual_loss.py, chaski simulate --stall) makes both agents claim the other lost.
agents: [left, right]
epoch: s
events: [s, e]
activities:
  - {id: a1, options: {left: [3, 4], right: [3, 4]}}
  - {id: a2, options: {left: [3, 4], right: [3, 4]}}
  - {id: a3, options: {left: [3, 4], right: [3, 4]}}
constraints:
  - {from: s, to: e, min: 0, max: 40}
  - {from: a1.end, to: e}
  - {from: a2.end, to: e}
  - {from: a3.end, to: e}
  - {from: a1.end, to: a3.start, min: 3}
  - {from: a2.end, to: a3.start, min: 3}
