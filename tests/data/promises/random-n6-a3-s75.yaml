format: chaski-plan/1
name: random-n6-a3-s75
agents: [left, right, third]
epoch: s
events: [e]
activities:
- id: A1
  options:
    left: [1.0, 7.0]
    right: [7.5, 8.0]
    third: [8.5, 9.5]
- id: A2
  options:
    left: [1.5, 4.5]
    right: [5.5, 6.0]
    third: [8.0, 9.0]
- id: A3
  options:
    left: [0.5, 4.5]
    right: [6.5, 7.0]
    third: [8.0, 9.5]
- id: A4
  options:
    left: [4.0, 5.0]
    right: [2.5, 3.5]
    third: [9.5, 10.0]
- id: A5
  options:
    left: [5.0, 9.0]
    right: [0.5, 1.0]
    third: [1.5, 2.5]
- id: A6
  options:
    left: [2.0, 5.0]
    right: [7.0, 9.5]
    third: [5.5, 6.0]
constraints:
- {from: A1.start, to: A2.start, min: -1.5, max: 7.5}
- {from: A1.start, to: A3.start, min: -1.0, max: 8.5}
- {from: A2.start, to: A3.start, min: -2.0, max: 7.5}
- {from: A2.end, to: A5.start, min: 0.0, max: 7.0}
- {from: A3.start, to: A5.start, min: 3.0, max: 12.0}
- {from: A5.start, to: A6.start, min: -1.5, max: 7.5}
- {from: A6.start, to: A4.start, min: -2.5, max: 6.5}
- {from: s, to: e, min: 0, max: 18.5}
- {from: A1.end, to: e}
- {from: A2.end, to: e}
- {from: A3.end, to: e}
- {from: A4.end, to: e}
- {from: A5.end, to: e}
- {from: A6.end, to: e}
