# Variant: the instructor shot needs a raised hand *while speaking* (fewer false
# activations when a hand goes up to fetch a tool).  Otherwise the default director.
description: raise a hand while speaking for the instructor shot

import: [common.yaml]

blackboard:
  presenting: false

main:
  parallel:
    - failure_is_success: {subtree: speech_modifiers}
    - failure_is_success:
        sequence: [{planner: infeasible, debounce: 1.5s}, safe_framing]
    - selector:
        - subtree: recovery
        - sequence:
            - cue: speaking
            - cue: raise_hand for 1.0s
            - set: {presenting: true}
            - shot: instructor
              preempt: true
          name: speak_and_raise
        - subtree: pointing
          presenting: "{presenting}"
        - sequence:
            - cue: two_hand_point for 0.3s
            - set: {presenting: false}
            - shot: orbit
              preempt: true
              dwell: 10s
        - sequence: [{check: {presenting: true}}, {shot: instructor}]
        - shot: action
        - hold
      name: shots
  name: director
  policy: success_on_all
  synchronise: false
