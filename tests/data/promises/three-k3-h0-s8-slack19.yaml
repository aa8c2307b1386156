format: chaski-plan/1
name: three-k3-h0-s8-slack19
agents: [left, right, third]
epoch: s
events: [e]
activities:
- id: RB1
  options:
    left: [9.0, 11.0]
    third: [11.0, 14.0]
- id: RB2
  options:
    right: [8.0, 9.0]
    third: [11.0, 14.0]
- id: RB3
  options:
    left: [11.0, 14.0]
    right: [11.0, 12.0]
    third: [7.0, 8.0]
constraints:
- {from: s, to: e, min: 0, max: 11.0625}
- {from: RB1.end, to: e, min: 0.0, max: null}
- {from: RB2.end, to: e, min: 0.0, max: null}
- {from: RB3.end, to: e, min: 0.0, max: null}
