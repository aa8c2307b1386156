format: chaski-plan/1
name: three-agents-survey-fetch-inspect
# Three agents: only c can survey the site and only c can inspect the stack's base, which it may
# start only twelve seconds in, once both fetches are done; a or b fetch two parts and stack them
# after the survey and the fetches, all within forty seconds. c idles between its survey and its
# inspection: restarting c there tests resuming (no candidate finishes without c).
agents: [a, b, c]
epoch: s
events: [s, e]
activities:
  - {id: survey, options: {c: [3, 4]}}
  - {id: fetch1, options: {a: [6, 7], b: [6, 8]}}
  - {id: fetch2, options: {a: [6, 8], b: [6, 7]}}
  - {id: inspect, options: {c: [2, 3]}}
  - {id: stack, options: {a: [3, 4], b: [3, 4]}}
constraints:
  - {from: s, to: e, min: 0, max: 40}
  - {from: s, to: inspect.start, min: 12}
  - {from: survey.end, to: stack.start}
  - {from: fetch1.end, to: inspect.start}
  - {from: fetch2.end, to: inspect.start}
  - {from: fetch1.end, to: stack.start}
  - {from: fetch2.end, to: stack.start}
  - {from: inspect.end, to: e}
  - {from: stack.end, to: e}
