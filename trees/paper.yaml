# The paper's director, as the prototype behaved (CHI 2023, section 4): no gaze cue, and the orbit
# runs its whole 10 s arc.  The default (stargazer.yaml) differs in these two points (issue #14).
#
#   recovery      subject lost -> hold the last framing, widen after 2 s
#   instructor    a hand above the shoulder for 1 s (then stays until the instructor points)
#   object/truck  single-hand pointing follows the pointing hand; a fast sweep trucks
#   orbit         two-hand pointing orbits the fingertips' midpoint for 10 s; an explicit cue
#                 (raise hand, single-hand pointing) interrupts it
#   action        the default: follow the hands
#
# Framing and angle run beside the shots: speech asks for tight framing or a high angle,
# a hand hidden behind the body (debounced) resets both.  When the planner reports the
# shot infeasible, the request becomes the shot library's nearest safe framing.
description: the paper's director as published (no gaze; the orbit runs its 10 s arc)

import: [common.yaml]

blackboard:
  presenting: false      # latched by the raise-hand cue, cleared by pointing

main:
  parallel:
    - failure_is_success: {subtree: speech_modifiers}
    - failure_is_success:
        sequence:
          - planner: infeasible
            debounce: 1.5s     # stay safe a while: the planner reports one tick late
          - safe_framing
    - selector:
        - subtree: recovery
        - sequence:
            - cue: raise_hand for 1.0s
            - set: {presenting: true}
            - shot: instructor
              preempt: true
        - subtree: pointing
          presenting: "{presenting}"
        - sequence:
            - cue: two_hand_point for 0.3s
            - set: {presenting: false}
            - shot: orbit
              preempt: true
              dwell: 10s       # the whole arc, unless an explicit cue cuts in
        - sequence:
            - check: {presenting: true}
            - shot: instructor
        - shot: action
        - hold
      name: shots
  name: director
  policy: success_on_all
  synchronise: false
