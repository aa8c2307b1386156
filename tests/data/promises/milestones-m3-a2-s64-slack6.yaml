format: chaski-plan/1
name: milestones-m3-a2-s64-slack6
agents: [left, right]
epoch: s
events: [m1, m2, m3]
activities:
- id: P1_1
  options:
    left: [6.0, 7.0]
    right: [7.0, 8.0]
- id: P1_2
  options:
    left: [2.0, 3.0]
- id: P2_1
  options:
    left: [9.0, 11.0]
    right: [6.0, 9.0]
- id: P2_2
  options:
    left: [4.0, 7.0]
    right: [6.0, 7.0]
- id: P3_1
  options:
    left: [6.0, 7.0]
    right: [6.0, 8.0]
- id: P3_2
  options:
    left: [6.0, 7.0]
    right: [6.0, 7.0]
constraints:
- {from: s, to: m3, min: 0, max: 21.0}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -2.0, max: 2.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -1.0, max: 2.0}
- {from: m1, to: m2, min: 0, max: null}
- {from: m2, to: P3_1.start, min: 0.0, max: null}
- {from: P3_1.end, to: m3, min: 0.0, max: null}
- {from: m2, to: P3_2.start, min: 0.0, max: null}
- {from: P3_2.end, to: m3, min: 0.0, max: null}
- {from: P3_1.start, to: P3_2.start, min: -2.0, max: 4.0}
- {from: m2, to: m3, min: 0, max: null}
