format: chaski-plan/1
name: tight-milestones-m2-a2-s51-slack2
agents: [left, right]
epoch: s
events: [m1, m2]
activities:
- id: P1_1
  options:
    left: [8.0, 10.0]
    right: [6.0, 8.0]
- id: P1_2
  options:
    left: [6.0, 7.0]
    right: [9.0, 12.0]
- id: P2_1
  options:
    left: [3.0, 5.0]
    right: [3.0, 6.0]
- id: P2_2
  options:
    left: [2.0, 3.0]
    right: [3.0, 5.0]
constraints:
- {from: s, to: m2, min: 0, max: 9.4375}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -3.0, max: 2.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -2.0, max: 3.0}
- {from: m1, to: m2, min: 0, max: null}
