format: chaski-plan/1
name: three-agents-long-survey
# The three-agent plan with a long survey: only c can survey, for twelve to sixteen seconds, and
# the stack needs it. Killing c mid-survey and restarting it tests the re-attach: the restarted
# agent resumes and takes its robot's running goal over (no candidate finishes without c).
agents: [a, b, c]
epoch: s
events: [s, e]
activities:
  - {id: survey, options: {c: [12, 16]}}
  - {id: fetch1, options: {a: [6, 7], b: [6, 8]}}
  - {id: fetch2, options: {a: [6, 8], b: [6, 7]}}
  - {id: stack, options: {a: [3, 4], b: [3, 4]}}
constraints:
  - {from: s, to: e, min: 0, max: 40}
  - {from: survey.end, to: stack.start}
  - {from: fetch1.end, to: stack.start}
  - {from: fetch2.end, to: stack.start}
  - {from: stack.end, to: e}
