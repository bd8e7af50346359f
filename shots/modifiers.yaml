# Modifiers change every shot on one axis.  A tree sets them (framing: tight, angle: high);
# "normal" and "standard" mean no modifier.  A shot can override or switch one off in its
# own `modifiers:` section.
modifiers:
  tight:
    axis: framing
    description: a closer look (speech "take a closer look")
    zoom: 2x                 # digital zoom; the camera keeps its distance
    weight_scale:
      smooth: 3              # the prototype's w_s 2.0 -> 6.0
  high:
    axis: angle
    description: a view from above (speech "look from the top")
    pitch: 90 deg
    weights:
      pitch: 1.0
      distance: 0.0          # the distance term drives the arm into singularities here
      orientation: 0.0

# What the library falls back to when the planner reports a request infeasible.
safe:
  distance_scale: 1.25
  min_distance: 0.35 m
  max_distance: 0.7 m
  weights: {smooth: 4.0, distance: 0.05, pitch: 0.0, orientation: 0.0, framing: 1.0}
