format: chaski-plan/1
name: paper-k3-h0-p3-s46-slack1
agents: [left, right]
epoch: s
events: [e]
activities:
- id: RB1
  options:
    left: [11.0, 12.0]
    right: [9.0, 12.0]
- id: RB2
  options:
    left: [7.0, 8.0]
    right: [9.0, 10.0]
- id: RB3
  options:
    left: [10.0, 12.0]
    right: [8.0, 10.0]
- id: task1
  options:
    right: [4.0, 6.0]
- id: task2
  options:
    right: [4.0, 6.0]
- id: task3
  options:
    left: [4.0, 5.0]
constraints:
- {from: s, to: e, min: 0, max: 21.8125}
- {from: RB1.end, to: e, min: 0.0, max: null}
- {from: RB2.end, to: e, min: 0.0, max: null}
- {from: RB3.end, to: e, min: 0.0, max: null}
- {from: task1.end, to: e, min: 0.0, max: null}
- {from: task2.end, to: e, min: 0.0, max: null}
- {from: task3.end, to: e, min: 0.0, max: null}
