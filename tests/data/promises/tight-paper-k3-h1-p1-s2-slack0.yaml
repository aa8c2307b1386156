format: chaski-plan/1
name: tight-paper-k3-h1-p1-s2-slack0
agents: [left, right]
epoch: s
events: [e]
activities:
- id: RB1
  options:
    left: [6.0, 7.0]
    right: [8.0, 10.0]
- id: RB2
  options:
    left: [10.0, 12.0]
    right: [6.0, 8.0]
- id: RB3
  options:
    left: [12.0, 15.0]
    right: [9.0, 11.0]
- id: pick_ball
  options:
    left: [5.0, 6.0]
- id: give_ball
  options:
    left: [6.0, 7.0]
- id: take_ball
  options:
    right: [6.0, 7.0]
- id: task1
  options:
    left: [4.0, 5.0]
constraints:
- {from: s, to: e, min: 0, max: 21.4375}
- {from: pick_ball.end, to: give_ball.start, min: 0.0, max: null}
- {from: give_ball.start, to: take_ball.start, min: 0, max: 0}
- {from: give_ball.end, to: take_ball.end, min: 0, max: 0}
- {from: RB1.end, to: e, min: 0.0, max: null}
- {from: RB2.end, to: e, min: 0.0, max: null}
- {from: RB3.end, to: e, min: 0.0, max: null}
- {from: pick_ball.end, to: e, min: 0.0, max: null}
- {from: give_ball.end, to: e, min: 0.0, max: null}
- {from: take_ball.end, to: e, min: 0.0, max: null}
- {from: task1.end, to: e, min: 0.0, max: null}
