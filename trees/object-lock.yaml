# Variant: a pointed-at object stays framed until the instructor gives a stop cue
# (a study participant asked for it).  Pointing frames the object and locks it; when the
# pointing ends the camera keeps the object framed (hold) until a hand is raised (which
# also gives the instructor shot) or hidden behind the body.
description: pointed-at objects stay framed until a stop cue (raise or hide a hand)

import: [common.yaml]

blackboard:
  locked: false

main:
  parallel:
    - failure_is_success: {subtree: speech_modifiers}
    - failure_is_success:
        sequence: [{planner: infeasible, debounce: 1.5s}, safe_framing]
    - selector:
        - subtree: recovery
        - sequence:                  # the stop cue releases the lock, then the tree goes on
            - check: {locked: true}
            - selector: [{cue: raise_hand for 1.0s}, {cue: hand_hidden for 0.3s}]
            - set: {locked: false}
            - failure
          name: stop
        - sequence:
            - cue: point debounce 0.3s
            - inverter: {cue: two_hand_forming debounce 0.5s} # a two-hand point forming or ending is no single-hand point
            - set: {locked: true}
            - shot: object
              preempt: true
          name: pointing
        - sequence:
            - check: {locked: true}
            - selector: [{shot: object}, hold]   # the pointing focus is gone: keep its framing
          name: locked
        - sequence:
            - cue: raise_hand for 1.0s
            - shot: instructor
              preempt: true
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
