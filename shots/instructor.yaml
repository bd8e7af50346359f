# Instructor shot (paper 4.3.2): the face centred horizontally, the eyes on the upper third
# line, the camera level and perpendicular to the shoulders.
kind: instructor
description: the instructor addressing the audience
subject:
  point: eyes
  fallback: head
  size: 0.2 m              # the prototype's face spread: D = 0.2 m / tan(30 deg) = 0.35 m
framing:
  fraction: 0.5
  place: upper_third       # eyes a third from the top
pitch: 0 deg               # level
orientation: shoulders
weights:
  smooth: 2.0
  distance: 0.2
  pitch: 2.0
  orientation: 1.0
  framing: 1.0
min_dwell: 2 s
modifiers:
  high: off                # a face from straight above shows the top of the head
