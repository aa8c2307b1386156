format: chaski-plan/1
name: three-agents-survey-fetch-stack
# Three agents: only c can survey the site; a, b or c fetch two parts; a or b stacks them once the
# survey and both fetches are done, all within forty seconds. Any two of a, b can finish once the
# survey is done, so losing c after it surveyed is survivable.
agents: [a, b, c]
epoch: s
events: [s, e]
activities:
  - {id: survey, options: {c: [3, 4]}}
  - {id: fetch1, options: {a: [6, 7], b: [6, 8]}}
  - {id: fetch2, options: {a: [6, 8], b: [6, 7]}}
  - {id: stack, options: {a: [3, 4], b: [3, 4]}}
constraints:
  - {from: s, to: e, min: 0, max: 40}
  - {from: survey.end, to: stack.start}
  - {from: fetch1.end, to: stack.start}
  - {from: fetch2.end, to: stack.start}
  - {from: stack.end, to: e}
