format: chaski-plan/1
name: paper-k4-h0-p2-s14-slack6
agents: [left, right]
epoch: s
events: [e]
activities:
- id: RB1
  options:
    left: [5.0, 8.0]
    right: [7.0, 8.0]
- id: RB2
  options:
    left: [10.0, 12.0]
    right: [8.0, 9.0]
- id: RB3
  options:
    left: [6.0, 7.0]
    right: [10.0, 12.0]
- id: RB4
  options:
    left: [7.0, 10.0]
    right: [5.0, 8.0]
- id: task1
  options:
    right: [2.0, 3.0]
- id: task2
  options:
    right: [3.0, 5.0]
constraints:
- {from: s, to: e, min: 0, max: 18.75}
- {from: RB1.end, to: e, min: 0.0, max: null}
- {from: RB2.end, to: e, min: 0.0, max: null}
- {from: RB3.end, to: e, min: 0.0, max: null}
- {from: RB4.end, to: e, min: 0.0, max: null}
- {from: task1.end, to: e, min: 0.0, max: null}
- {from: task2.end, to: e, min: 0.0, max: null}
