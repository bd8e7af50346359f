# Object shot (paper 4.3.4): follow the point just beyond the pointing fingertip.
kind: object
description: what the instructor points at
subject:
  point: pointing_focus
  size: 0.12 m             # the prototype's pointing spread: D = 0.12 m / tan(30 deg) = 0.21 m
framing:
  fraction: 0.5
pitch: free
orientation: free
weights:
  smooth: 2.0
  distance: 0.2
  pitch: 0.0
  orientation: 0.0
  framing: 1.0
min_dwell: 0.5 s
