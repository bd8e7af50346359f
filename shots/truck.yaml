# Truck (paper 4.3.4): while the finger sweeps horizontally, follow it and look
# perpendicular to its trace, so the camera moves sideways.
kind: truck
description: sideways move along the finger's sweep
subject:
  point: pointing_aim      # the paper's point beyond the fingertip, every frame (pointing_focus stays on
  fallback: pointing_tip   # what the finger pointed at while it holds still)
  size: 0.12 m
framing:
  fraction: 0.5
pitch: free
orientation: finger_trace
movement: truck
weights:
  smooth: 2.0
  distance: 0.2
  pitch: 0.0
  orientation: 0.5
  framing: 1.0
min_dwell: 1 s
