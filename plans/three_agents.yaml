format: chaski-plan/1
name: three-agents-survey-fetch-stack
# Three agents: only c can survey the site; a, b or c fetch two parts; a or b stacks them once the
# survey and both fetches are done, all within thirty seconds. Any two of a, b can finish once the
# survey is done, so losing c after it surveyed is survivable.
agents: [a, b, c]
epoch: s
events: [s, e]
activities:
  - {id: survey, options: {c: [2, 3]}}
  - {id: fetch1, options: {a: [3, 4], b: [3, 5]}}
  - {id: fetch2, options: {a: [3, 5], b: [3, 4]}}
  - {id: stack, options: {a: [2, 3], b: [2, 3]}}
constraints:
  - {from: s, to: e, min: 0, max: 30}
  - {from: survey.end, to: stack.start}
  - {from: fetch1.end, to: stack.start}
  - {from: fetch2.end, to: stack.start}
  - {from: stack.end, to: e}
