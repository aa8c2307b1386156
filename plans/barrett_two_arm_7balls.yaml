format: chaski-plan/1
name: barrett-two-arm-7-balls
# The two-arm scenario of plans/barrett_two_arm.yaml with seven shared balls instead of four
# (13 activities, deadline 90 s): beyond the scale issue 12 asks for. The extra locations
# alternate between the arms' near sides (odd: left nearer, even: right nearer, after loc4).
# No motions section: the simulated workcell (chaski_sim) has four ball locations.
agents: [left, right]
epoch: s
events: [s, e]
activities:
  - {id: loc1, options: {left: [8, 10], right: [11, 13]}}
  - {id: loc2, options: {left: [8, 10], right: [11, 13]}}
  - {id: loc3, options: {left: [11, 13], right: [8, 10]}}
  - {id: loc4, options: {left: [11, 13], right: [8, 10]}}
  - {id: loc5, options: {left: [8, 10], right: [11, 13]}}
  - {id: loc6, options: {left: [11, 13], right: [8, 10]}}
  - {id: loc7, options: {left: [8, 10], right: [11, 13]}}
  - {id: pick_striped_left, options: {left: [4, 6]}}
  - {id: pick_striped_right, options: {right: [4, 6]}}
  # hand-over of the left arm's striped ball: left gives, right takes, together
  - {id: give_left, options: {left: [5, 7]}}
  - {id: take_left, options: {right: [5, 7]}}
  # hand-over of the right arm's striped ball
  - {id: give_right, options: {right: [5, 7]}}
  - {id: take_right, options: {left: [5, 7]}}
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
  - {from: loc5.end, to: e}
  - {from: loc6.end, to: e}
  - {from: loc7.end, to: e}
  - {from: take_left.end, to: e}
  - {from: take_right.end, to: e}
