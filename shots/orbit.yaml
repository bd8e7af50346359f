# Orbit (paper 5.4.2): an arc of pi/4 at 0.6 m around the fingertips' midpoint lowered by
# 0.1 m, pitch pi/6, over 10 s.  The planner follows the moving reference; the centre may
# move and the shot may end at any tick.
kind: orbit
description: an arc around what both hands present
subject:
  point: fingertip_mid
  offset: [0, 0, -0.1 m]
  size: 0.18 m             # the prototype's two-hand pointing spread
framing:
  distance: 0.6 m
pitch: 30 deg
orientation: free
movement:
  orbit:
    radius: 0.6 m
    pitch: 30 deg
    arc: 45 deg
    duration: 10 s
    direction: ccw
weights:
  smooth: 2.0
  distance: 0.2
  pitch: 1.0
  orientation: 0.0
  framing: 1.0
min_dwell: 3 s
modifiers:
  high: off                # the orbit has its own pitch
