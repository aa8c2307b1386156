format: chaski-plan/1
name: three-k4-h1-s2-slack1
agents: [left, right, third]
epoch: s
events: [e]
activities:
- id: RB1
  options:
    left: [12.0, 15.0]
    right: [8.0, 10.0]
- id: RB2
  options:
    left: [11.0, 14.0]
    right: [12.0, 13.0]
    third: [8.0, 11.0]
- id: RB3
  options:
    left: [12.0, 15.0]
    right: [10.0, 11.0]
    third: [8.0, 9.0]
- id: RB4
  options:
    left: [9.0, 12.0]
    right: [11.0, 12.0]
- id: pick_ball
  options:
    third: [3.0, 4.0]
- id: give_ball
  options:
    third: [5.0, 7.0]
- id: take_ball
  options:
    left: [5.0, 7.0]
constraints:
- {from: s, to: e, min: 0, max: 18.5625}
- {from: pick_ball.end, to: give_ball.start, min: 0.0, max: null}
- {from: give_ball.start, to: take_ball.start, min: 0, max: 0}
- {from: give_ball.end, to: take_ball.end, min: 0, max: 0}
- {from: RB1.end, to: e, min: 0.0, max: null}
- {from: RB2.end, to: e, min: 0.0, max: null}
- {from: RB3.end, to: e, min: 0.0, max: null}
- {from: RB4.end, to: e, min: 0.0, max: null}
- {from: pick_ball.end, to: e, min: 0.0, max: null}
- {from: give_ball.end, to: e, min: 0.0, max: null}
- {from: take_ball.end, to: e, min: 0.0, max: null}
