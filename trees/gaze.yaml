# Variant: looking at the camera gives the instructor shot (instead of raising a hand).
# The shot lasts while the instructor keeps facing the camera (glances away shorter than
# 0.5 s are ignored); everything else is the default director.
description: facing the camera for 1 s gives the instructor shot

import: [common.yaml]

blackboard:
  presenting: false      # unused here; the pointing subtree clears it

main:
  parallel:
    - failure_is_success: {subtree: speech_modifiers}
    - failure_is_success:
        sequence: [{planner: infeasible, debounce: 1.5s}, safe_framing]
    - selector:
        - subtree: recovery
        - subtree: pointing
          presenting: "{presenting}"
        - sequence:
            - cue: facing_camera for 1.0s debounce 0.5s
            - shot: instructor
              preempt: true
          name: gaze
        - sequence:
            - cue: two_hand_point for 0.3s
            - shot: orbit
              preempt: true
              dwell: 10s
        - shot: action
        - hold
      name: shots
  name: director
  policy: success_on_all
  synchronise: false
