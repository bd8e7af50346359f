# A short tour of the paper's cues, for `stargazer tree tick` and the director tests.
rate: 10
duration: 40s
always: [hands_visible, head_visible]
cues:
  - {flag: raise_hand, from: 1s, to: 2.5s}            # instructor (after 1 s)
  - {flag: point_right, from: 4s, to: 6s}             # object, then back to action
  - {flag: [point_right, sweep], from: 8s, to: 9s}    # truck
  - {flag: point_right, from: 9s, to: 9.5s}
  - {flag: [point_left, point_right], from: 12s, to: 13s}   # orbit (10 s arc)
  - {flag: speech_tight, at: 24s}                     # tight framing
  - {flag: speech_high, at: 25s}                      # high angle
  - {flag: hand_hidden, from: 27s, to: 27.5s}         # reset both
  - {flag: subject_lost, from: 30s, to: 34s, hide: [hands_mid]}   # hold, then widen
  - {planner: infeasible, from: 36s, to: 36.3s}       # nearest safe framing
