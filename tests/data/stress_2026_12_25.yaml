# Plans from the stress runs of 2026-12-25 (plans 1000-1083 at sim seed 41, 1100-1183 at seed 45, 1500-1583 at seed 61, and the
# first concurrent plans at seed 1), as chaski_core.families generates them now (tight 1039, milestones 1161, random 1530,
# concurrent 1, 24, 29, 39; later tight 2539); kept here against later changes of the generators.
format: chaski-plan/1
name: tight-milestones-m2-a3-s1039-slack0
agents: [left, right]
epoch: s
events: [m1, m2]
activities:
- id: P1_1
  options:
    right: [2.0, 3.0]
- id: P1_2
  options:
    left: [3.0, 4.0]
    right: [2.0, 4.0]
- id: P1_3
  options:
    left: [5.0, 7.0]
    right: [3.0, 5.0]
- id: P2_1
  options:
    right: [2.0, 4.0]
- id: P2_2
  options:
    left: [5.0, 6.0]
    right: [8.0, 10.0]
- id: P2_3
  options:
    right: [3.0, 5.0]
constraints:
- {from: s, to: m2, min: 0, max: 10.6875}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_3.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -1.0, max: 4.0}
- {from: P1_2.start, to: P1_3.start, min: -1.0, max: 2.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_3.start, min: 0.0, max: null}
- {from: P2_3.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -3.0, max: 3.0}
- {from: P2_2.start, to: P2_3.start, min: -3.0, max: 3.0}
- {from: m1, to: m2, min: 0, max: null}
---
format: chaski-plan/1
name: milestones-m2-a3-s1161-slack2
agents: [left, right]
epoch: s
events: [m1, m2]
activities:
- id: P1_1
  options:
    right: [2.0, 5.0]
- id: P1_2
  options:
    left: [8.0, 11.0]
    right: [6.0, 7.0]
- id: P1_3
  options:
    left: [8.0, 10.0]
    right: [6.0, 9.0]
- id: P2_1
  options:
    left: [5.0, 6.0]
    right: [4.0, 5.0]
- id: P2_2
  options:
    left: [2.0, 3.0]
    right: [5.0, 6.0]
- id: P2_3
  options:
    left: [2.0, 3.0]
    right: [4.0, 6.0]
constraints:
- {from: s, to: m2, min: 0, max: 13.625}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_3.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -1.0, max: 3.0}
- {from: P1_2.start, to: P1_3.start, min: -2.0, max: 4.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_3.start, min: 0.0, max: null}
- {from: P2_3.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -3.0, max: 2.0}
- {from: P2_2.start, to: P2_3.start, min: -3.0, max: 2.0}
- {from: m1, to: m2, min: 0, max: null}
---
format: chaski-plan/1
name: random-n5-a2-s1530
agents: [left, right]
epoch: s
events: [e]
activities:
- id: A1
  options:
    left: [5.5, 10.0]
    right: [2.0, 4.5]
- id: A2
  options:
    left: [0.5, 6.0]
    right: [7.0, 9.5]
- id: A3
  options:
    left: [7.5, 8.0]
    right: [9.5, 10.0]
- id: A4
  options:
    left: [1.5, 7.0]
    right: [7.5, 8.0]
- id: A5
  options:
    left: [5.5, 6.0]
    right: [6.5, 7.0]
constraints:
- {from: A1.start, to: A2.start, min: -0.5, max: 5.0}
- {from: A1.end, to: A3.start, min: 0.0, max: 2.0}
- {from: A2.end, to: A3.start, min: 0.0, max: 2.0}
- {from: A3.start, to: A4.start, min: 0.0, max: 4.5}
- {from: A3.start, to: A5.start, min: 8.0, max: 10.0}
- {from: A4.end, to: A5.start, min: 1.5, max: 3.0}
- {from: s, to: e, min: 0, max: 27.0}
- {from: A1.end, to: e}
- {from: A2.end, to: e}
- {from: A3.end, to: e}
- {from: A4.end, to: e}
- {from: A5.end, to: e}
---
format: chaski-plan/1
name: concurrent-p2-a2-s1-slack12
agents: [left, right]
epoch: s
events: [e]
activities:
- id: C1a
  options:
    left: [6.0, 11.0]
- id: C1b
  options:
    left: [3.0, 4.0]
    right: [3.0, 5.0]
- id: J1
  options:
    right: [3.0, 4.0]
- id: C2a
  options:
    left: [5.0, 10.0]
- id: C2b
  options:
    right: [3.0, 6.0]
- id: J2
  options:
    right: [1.0, 2.0]
- id: task1
  options:
    left: [3.0, 4.0]
constraints:
- {from: s, to: e, min: 0, max: 18.0625}
- {from: C1a.start, to: C1b.start, min: -2.0, max: 3.0}
- {from: C1a.end, to: J1.start, min: 0.0, max: 2.0}
- {from: C1b.end, to: J1.start, min: 0.0, max: 2.0}
- {from: C2a.start, to: C2b.start, min: -0.0, max: 1.0}
- {from: C2a.end, to: J2.start, min: 0.0, max: 1.0}
- {from: C2b.end, to: J2.start, min: 0.0, max: 1.0}
- {from: J1.end, to: C2a.start, min: 0.0, max: null}
- {from: J1.end, to: C2b.start, min: 0.0, max: null}
- {from: C1a.end, to: e, min: 0.0, max: null}
- {from: C1b.end, to: e, min: 0.0, max: null}
- {from: J1.end, to: e, min: 0.0, max: null}
- {from: C2a.end, to: e, min: 0.0, max: null}
- {from: C2b.end, to: e, min: 0.0, max: null}
- {from: J2.end, to: e, min: 0.0, max: null}
- {from: task1.end, to: e, min: 0.0, max: null}
---
format: chaski-plan/1
name: concurrent-p2-a2-s24-slack15
agents: [left, right]
epoch: s
events: [e]
activities:
- id: C1a
  options:
    left: [3.0, 6.0]
    right: [7.0, 11.0]
- id: C1b
  options:
    left: [3.0, 6.0]
    right: [3.0, 7.0]
- id: J1
  options:
    left: [1.0, 3.0]
- id: C2a
  options:
    right: [5.0, 8.0]
- id: C2b
  options:
    left: [6.0, 11.0]
    right: [7.0, 8.0]
- id: J2
  options:
    left: [1.0, 3.0]
- id: task1
  options:
    left: [4.0, 5.0]
constraints:
- {from: s, to: e, min: 0, max: 19.0625}
- {from: C1a.start, to: C1b.start, min: -0.0, max: 1.0}
- {from: C1a.end, to: J1.start, min: 0.0, max: 3.0}
- {from: C1b.end, to: J1.start, min: 0.0, max: 3.0}
- {from: C2a.start, to: C2b.start, min: -2.0, max: 3.0}
- {from: C2a.end, to: J2.start, min: 0.0, max: 1.0}
- {from: C2b.end, to: J2.start, min: 0.0, max: 1.0}
- {from: J1.end, to: C2a.start, min: 0.0, max: null}
- {from: J1.end, to: C2b.start, min: 0.0, max: null}
- {from: C1a.end, to: e, min: 0.0, max: null}
- {from: C1b.end, to: e, min: 0.0, max: null}
- {from: J1.end, to: e, min: 0.0, max: null}
- {from: C2a.end, to: e, min: 0.0, max: null}
- {from: C2b.end, to: e, min: 0.0, max: null}
- {from: J2.end, to: e, min: 0.0, max: null}
- {from: task1.end, to: e, min: 0.0, max: null}
---
format: chaski-plan/1
name: concurrent-p2-a2-s29-slack12
agents: [left, right]
epoch: s
events: [e]
activities:
- id: C1a
  options:
    left: [5.0, 10.0]
- id: C1b
  options:
    left: [7.0, 10.0]
    right: [3.0, 8.0]
- id: J1
  options:
    right: [1.0, 3.0]
- id: C2a
  options:
    left: [4.0, 7.0]
- id: C2b
  options:
    left: [5.0, 6.0]
    right: [7.0, 9.0]
- id: J2
  options:
    left: [1.0, 3.0]
- id: task1
  options:
    right: [5.0, 6.0]
constraints:
- {from: s, to: e, min: 0, max: 21.5}
- {from: C1a.start, to: C1b.start, min: -0.0, max: 0.0}
- {from: C1a.end, to: J1.start, min: 0.0, max: 1.0}
- {from: C1b.end, to: J1.start, min: 0.0, max: 1.0}
- {from: C2a.start, to: C2b.start, min: -2.0, max: 1.0}
- {from: C2a.end, to: J2.start, min: 0.0, max: 2.0}
- {from: C2b.end, to: J2.start, min: 0.0, max: 2.0}
- {from: J1.end, to: C2a.start, min: 0.0, max: null}
- {from: J1.end, to: C2b.start, min: 0.0, max: null}
- {from: C1a.end, to: e, min: 0.0, max: null}
- {from: C1b.end, to: e, min: 0.0, max: null}
- {from: J1.end, to: e, min: 0.0, max: null}
- {from: C2a.end, to: e, min: 0.0, max: null}
- {from: C2b.end, to: e, min: 0.0, max: null}
- {from: J2.end, to: e, min: 0.0, max: null}
- {from: task1.end, to: e, min: 0.0, max: null}
---
format: chaski-plan/1
name: concurrent-p1-a3-s39-slack20
agents: [left, right, third]
epoch: s
events: [e]
activities:
- id: C1a
  options:
    left: [8.0, 11.0]
    right: [3.0, 8.0]
    third: [7.0, 9.0]
- id: C1b
  options:
    left: [7.0, 12.0]
    right: [7.0, 8.0]
    third: [7.0, 8.0]
- id: J1
  options:
    left: [1.0, 2.0]
- id: task1
  options:
    third: [4.0, 5.0]
constraints:
- {from: s, to: e, min: 0, max: 10.375}
- {from: C1a.start, to: C1b.start, min: -2.0, max: 0.0}
- {from: C1a.end, to: J1.start, min: 0.0, max: 1.0}
- {from: C1b.end, to: J1.start, min: 0.0, max: 1.0}
- {from: C1a.end, to: e, min: 0.0, max: null}
- {from: C1b.end, to: e, min: 0.0, max: null}
- {from: J1.end, to: e, min: 0.0, max: null}
- {from: task1.end, to: e, min: 0.0, max: null}
---
# concurrent 1931 (plans 1900-1983 at sim seed 77, a later session of 2026-12-25)
format: chaski-plan/1
name: concurrent-p2-a2-s1931-slack2
agents: [left, right]
epoch: s
events: [e]
activities:
- id: C1a
  options:
    left: [4.0, 5.0]
    right: [4.0, 8.0]
- id: C1b
  options:
    left: [3.0, 7.0]
    right: [4.0, 7.0]
- id: J1
  options:
    right: [2.0, 4.0]
- id: C2a
  options:
    left: [6.0, 9.0]
    right: [8.0, 10.0]
- id: C2b
  options:
    left: [4.0, 6.0]
    right: [6.0, 9.0]
- id: J2
  options:
    right: [3.0, 5.0]
- id: task1
  options:
    right: [4.0, 6.0]
constraints:
- {from: s, to: e, min: 0, max: 20.8125}
- {from: C1a.start, to: C1b.start, min: -1.0, max: 1.0}
- {from: C1a.end, to: J1.start, min: 0.0, max: 1.0}
- {from: C1b.end, to: J1.start, min: 0.0, max: 1.0}
- {from: C2a.start, to: C2b.start, min: -2.0, max: 3.0}
- {from: C2a.end, to: J2.start, min: 0.0, max: 2.0}
- {from: C2b.end, to: J2.start, min: 0.0, max: 2.0}
- {from: J1.end, to: C2a.start, min: 0.0, max: null}
- {from: J1.end, to: C2b.start, min: 0.0, max: null}
- {from: C1a.end, to: e, min: 0.0, max: null}
- {from: C1b.end, to: e, min: 0.0, max: null}
- {from: J1.end, to: e, min: 0.0, max: null}
- {from: C2a.end, to: e, min: 0.0, max: null}
- {from: C2b.end, to: e, min: 0.0, max: null}
- {from: J2.end, to: e, min: 0.0, max: null}
- {from: task1.end, to: e, min: 0.0, max: null}
---
# milestones 2049 (plans 2000-2083 at sim seed 81): completes at 1fc6634; failed under a first, broader form of the s1931 rule
format: chaski-plan/1
name: milestones-m3-a2-s2049-slack9
agents: [left, right]
epoch: s
events: [m1, m2, m3]
activities:
- id: P1_1
  options:
    left: [3.0, 6.0]
    right: [2.0, 5.0]
- id: P1_2
  options:
    left: [5.0, 8.0]
    right: [6.0, 9.0]
- id: P2_1
  options:
    left: [6.0, 9.0]
    right: [5.0, 6.0]
- id: P2_2
  options:
    left: [3.0, 5.0]
    right: [2.0, 3.0]
- id: P3_1
  options:
    left: [4.0, 5.0]
    right: [6.0, 9.0]
- id: P3_2
  options:
    left: [2.0, 5.0]
constraints:
- {from: s, to: m3, min: 0, max: 18.625}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -2.0, max: 2.0}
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
- {from: P3_1.start, to: P3_2.start, min: -2.0, max: 2.0}
- {from: m2, to: m3, min: 0, max: null}
---
format: chaski-plan/1
name: tight-milestones-m2-a3-s2539-slack2
agents: [left, right]
epoch: s
events: [m1, m2]
activities:
- id: P1_1
  options:
    left: [3.0, 5.0]
    right: [2.0, 5.0]
- id: P1_2
  options:
    left: [2.0, 5.0]
    right: [1.0, 3.0]
- id: P1_3
  options:
    left: [3.0, 5.0]
    right: [6.0, 8.0]
- id: P2_1
  options:
    left: [3.0, 6.0]
    right: [5.0, 6.0]
- id: P2_2
  options:
    left: [2.0, 4.0]
    right: [3.0, 6.0]
- id: P2_3
  options:
    left: [2.0, 4.0]
    right: [2.0, 5.0]
constraints:
- {from: s, to: m2, min: 0, max: 8.6875}
- {from: P1_1.end, to: m1, min: 0.0, max: null}
- {from: P1_2.end, to: m1, min: 0.0, max: null}
- {from: P1_3.end, to: m1, min: 0.0, max: null}
- {from: P1_1.start, to: P1_2.start, min: -2.0, max: 2.0}
- {from: P1_2.start, to: P1_3.start, min: -1.0, max: 3.0}
- {from: m1, to: P2_1.start, min: 0.0, max: null}
- {from: P2_1.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_2.start, min: 0.0, max: null}
- {from: P2_2.end, to: m2, min: 0.0, max: null}
- {from: m1, to: P2_3.start, min: 0.0, max: null}
- {from: P2_3.end, to: m2, min: 0.0, max: null}
- {from: P2_1.start, to: P2_2.start, min: -1.0, max: 4.0}
- {from: P2_2.start, to: P2_3.start, min: -2.0, max: 3.0}
- {from: m1, to: m2, min: 0, max: null}
