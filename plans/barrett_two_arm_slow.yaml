format: chaski-plan/1
name: barrett-two-arm-balls-slow
# The paper's two-arm scenario (plans/barrett_two_arm.yaml) with room for a slowed arm: the same
# best times, but every option may take up to three times its best (the paper's plan allows its
# best plus two seconds, so an arm more than ~1.19x slower misses its windows), and the deadline
# is ninety seconds. A slowed arm finishes late in its windows, its claims come later, and the
# other arm claims the shared balls it is not free for (docs/demo/README.md, "A slowed arm").
agents: [left, right]
epoch: s
events: [s, e]
activities:
  - {id: loc1, options: {left: [8, 24], right: [11, 33]}}
  - {id: loc2, options: {left: [8, 24], right: [11, 33]}}
  - {id: loc3, options: {left: [11, 33], right: [8, 24]}}
  - {id: loc4, options: {left: [11, 33], right: [8, 24]}}
  - {id: pick_striped_left, options: {left: [4, 12]}}
  - {id: pick_striped_right, options: {right: [4, 12]}}
  # hand-over of the left arm's striped ball: left gives, right takes, together
  - {id: give_left, options: {left: [5, 15]}}
  - {id: take_left, options: {right: [5, 15]}}
  # hand-over of the right arm's striped ball
  - {id: give_right, options: {right: [5, 15]}}
  - {id: take_right, options: {left: [5, 15]}}
constraints:
  - {from: s, to: e, min: 0, max: 90}
  - {from: pick_striped_left.end, to: give_left.start}
  - {from: pick_striped_right.end, to: give_right.start}
  - {from: give_left.start, to: take_left.start, min: 0, max: 0}
  - {from: give_left.end, to: take_left.end, min: 0, max: 0}
  - {from: give_right.start, to: take_right.start, min: 0, max: 0}
  - {from: give_right.end, to: take_right.end, min: 0, max: 0}
  - {from: loc1.end, to: e}
  - {from: loc2.end, to: e}
  - {from: loc3.end, to: e}
  - {from: loc4.end, to: e}
  - {from: take_left.end, to: e}
  - {from: take_right.end, to: e}
# What each activity means to the simulated arms (chaski_sim); see docs/plan-format.md.
motions:
  loc1: {motion: remove_ball, location: 1}
  loc2: {motion: remove_ball, location: 2}
  loc3: {motion: remove_ball, location: 3}
  loc4: {motion: remove_ball, location: 4}
  pick_striped_left: {motion: pick_striped}
  pick_striped_right: {motion: pick_striped}
  give_left: {motion: give, partner: take_left}
  take_left: {motion: take, partner: give_left}
  give_right: {motion: give, partner: take_right}
  take_right: {motion: take, partner: give_right}
