# Plans from the stress runs of 2026-12-24 (plans 600-683 at sim seed 25, 700-783 at seed 29 and 800-883 at seed 33),
# as chaski_core.families generates them now; kept here against later changes of the generators.
format: chaski-plan/1
name: tight-milestones-m2-a3-s649-slack2
agents: [left, right]
epoch: s
events: [m1, m2]
activities:
- id: P1_1
  options:
    left: [6.0, 7.0]
    right: [6.0, 9.0]
- id: P1_2
  options:
    right: [4.0, 7.0]
- id: P1_3
  options:
    left: [2.0, 4.0]
- id: P2_1
  options:
    left: [2.0, 4.0]
    right: [2.0, 4.0]
- id: P2_2
  options:
    right: [2.0, 5.0]
- id: P2_3
  options:
    left: [3.0, 6.0]
constraints:
- {from: s, to: m2, min: 0, max: 13.875}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_3.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -1.0, max: 4.0}
- {from: P1_2.start, to: P1_3.start, min: -2.0, max: 3.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_3.start, min: 0.0, max: null}
- {from: P2_3.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -2.0, max: 2.0}
- {from: P2_2.start, to: P2_3.start, min: -2.0, max: 4.0}
- {from: m1, to: m2, min: 0, max: null}
---
format: chaski-plan/1
name: tight-milestones-m2-a3-s647-slack0
agents: [left, right]
epoch: s
events: [m1, m2]
activities:
- id: P1_1
  options:
    left: [3.0, 4.0]
    right: [6.0, 7.0]
- id: P1_2
  options:
    left: [3.0, 5.0]
    right: [3.0, 5.0]
- id: P1_3
  options:
    left: [4.0, 5.0]
    right: [4.0, 7.0]
- id: P2_1
  options:
    left: [6.0, 7.0]
    right: [3.0, 5.0]
- id: P2_2
  options:
    left: [4.0, 5.0]
    right: [5.0, 6.0]
- id: P2_3
  options:
    left: [7.0, 10.0]
    right: [5.0, 8.0]
constraints:
- {from: s, to: m2, min: 0, max: 15.6875}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_3.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -1.0, max: 1.0}
- {from: P1_2.start, to: P1_3.start, min: -3.0, max: 3.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_3.start, min: 0.0, max: null}
- {from: P2_3.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -3.0, max: 1.0}
- {from: P2_2.start, to: P2_3.start, min: -3.0, max: 4.0}
- {from: m1, to: m2, min: 0, max: null}
---
format: chaski-plan/1
name: milestones-m3-a2-s609-slack12
agents: [left, right]
epoch: s
events: [m1, m2, m3]
activities:
- id: P1_1
  options:
    left: [7.0, 9.0]
    right: [5.0, 8.0]
- id: P1_2
  options:
    left: [5.0, 7.0]
    right: [4.0, 7.0]
- id: P2_1
  options:
    left: [5.0, 7.0]
    right: [4.0, 5.0]
- id: P2_2
  options:
    left: [5.0, 8.0]
    right: [5.0, 7.0]
- id: P3_1
  options:
    left: [1.0, 2.0]
    right: [2.0, 5.0]
- id: P3_2
  options:
    left: [1.0, 3.0]
    right: [2.0, 5.0]
constraints:
- {from: s, to: m3, min: 0, max: 14.6875}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -2.0, max: 4.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -3.0, max: 3.0}
- {from: m1, to: m2, min: 0, max: null}
- {from: m2, to: P3_1.start, min: 0.0, max: null}
- {from: P3_1.end, to: m3, min: 0.0, max: null}
- {from: m2, to: P3_2.start, min: 0.0, max: null}
- {from: P3_2.end, to: m3, min: 0.0, max: null}
- {from: P3_1.start, to: P3_2.start, min: -1.0, max: 2.0}
- {from: m2, to: m3, min: 0, max: null}
---
format: chaski-plan/1
name: tight-milestones-m2-a3-s617-slack2
agents: [left, right]
epoch: s
events: [m1, m2]
activities:
- id: P1_1
  options:
    left: [6.0, 8.0]
    right: [5.0, 6.0]
- id: P1_2
  options:
    left: [6.0, 8.0]
    right: [4.0, 7.0]
- id: P1_3
  options:
    left: [4.0, 5.0]
    right: [6.0, 7.0]
- id: P2_1
  options:
    left: [4.0, 6.0]
    right: [4.0, 5.0]
- id: P2_2
  options:
    left: [3.0, 4.0]
    right: [2.0, 5.0]
- id: P2_3
  options:
    left: [3.0, 6.0]
    right: [6.0, 8.0]
constraints:
- {from: s, to: m2, min: 0, max: 18.0}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_3.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -2.0, max: 4.0}
- {from: P1_2.start, to: P1_3.start, min: -3.0, max: 2.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_3.start, min: 0.0, max: null}
- {from: P2_3.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -2.0, max: 3.0}
- {from: P2_2.start, to: P2_3.start, min: -3.0, max: 3.0}
- {from: m1, to: m2, min: 0, max: null}
---
format: chaski-plan/1
name: milestones-m2-a3-s805-slack18
agents: [left, right]
epoch: s
events: [m1, m2]
activities:
- id: P1_1
  options:
    left: [5.0, 7.0]
    right: [6.0, 8.0]
- id: P1_2
  options:
    left: [6.0, 8.0]
- id: P1_3
  options:
    left: [2.0, 4.0]
    right: [3.0, 4.0]
- id: P2_1
  options:
    left: [2.0, 4.0]
    right: [2.0, 4.0]
- id: P2_2
  options:
    left: [2.0, 4.0]
    right: [3.0, 4.0]
- id: P2_3
  options:
    left: [5.0, 7.0]
    right: [4.0, 7.0]
constraints:
- {from: s, to: m2, min: 0, max: 19.25}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_3.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -3.0, max: 4.0}
- {from: P1_2.start, to: P1_3.start, min: -1.0, max: 2.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_3.start, min: 0.0, max: null}
- {from: P2_3.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -1.0, max: 1.0}
- {from: P2_2.start, to: P2_3.start, min: -2.0, max: 3.0}
- {from: m1, to: m2, min: 0, max: null}
---
format: chaski-plan/1
name: tight-milestones-m2-a3-s739-slack1
agents: [left, right]
epoch: s
events: [m1, m2]
activities:
- id: P1_1
  options:
    left: [3.0, 4.0]
    right: [3.0, 5.0]
- id: P1_2
  options:
    left: [5.0, 7.0]
    right: [6.0, 7.0]
- id: P1_3
  options:
    left: [5.0, 8.0]
- id: P2_1
  options:
    left: [2.0, 3.0]
    right: [3.0, 4.0]
- id: P2_2
  options:
    left: [4.0, 6.0]
- id: P2_3
  options:
    left: [3.0, 6.0]
    right: [2.0, 5.0]
constraints:
- {from: s, to: m2, min: 0, max: 13.75}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_3.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -3.0, max: 2.0}
- {from: P1_2.start, to: P1_3.start, min: -1.0, max: 2.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_3.start, min: 0.0, max: null}
- {from: P2_3.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -3.0, max: 2.0}
- {from: P2_2.start, to: P2_3.start, min: -2.0, max: 2.0}
- {from: m1, to: m2, min: 0, max: null}
