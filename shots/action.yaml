# Action shot (paper 4.3.1, the default): follow both hands, framed so the sphere holding
# the last 5 s of hand movement fills the frame, looking perpendicular to the shoulders.
kind: action
description: both hands at work, with room for the last 5 s of movement
subject:
  point: hands_mid
  fallback: [fingertip_right, fingertip_left]   # one hand hidden: follow the other
  size:                                         # diameter of the 5 s sphere
    value: hands_spread                         # mean distance to the centroid, last 5 s
    scale: 2
    default: 0.15 m                             # until 5 s of data exist
    min: 0.10 m
    max: 0.25 m
  predict: 0.05 s          # hands move in short reaches, sensed with mm of noise: their velocity
                           # fades over 0.05 s (0.15 s framed them worse on 5 of 6 takes, #14)
framing:
  fraction: 0.5            # D = size / tan(30 deg), the prototype's rule
  place: center
pitch: free
orientation: shoulders
weights:
  smooth: 2.0
  distance: 0.2
  pitch: 0.0
  orientation: 0.5
  framing: 1.0
min_dwell: 1 s
