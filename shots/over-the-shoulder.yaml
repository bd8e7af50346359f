# A new shot written without Python: the hands seen from above and beside the instructor,
# about where their own shoulder would see them from.  (The arm stands across the table, so
# this is the closest it gets to a true over-the-shoulder view.)
kind: action
description: the hands from high and to the instructor's right
subject:
  point: hands_mid
  size: {value: hands_spread, scale: 2, default: 0.15 m}
framing:
  fraction: 0.4
  place: [0.5, 0.55]
pitch: 50 deg
orientation:
  rule: shoulders
  rotate: 40 deg           # swing round towards the instructor's right shoulder
weights:
  smooth: 2.0
  distance: 0.2
  pitch: 1.0
  orientation: 0.5
  framing: 1.0
min_dwell: 2 s
