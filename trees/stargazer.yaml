# Stargazer's default director: the paper's behaviour (CHI 2023, section 4) and priorities,
# with two changes a viewer asked for (issue #14; trees/paper.yaml keeps the paper's):
#
#   recovery      subject lost -> hold the last framing, widen after 2 s
#   instructor    a hand above the shoulder for 1 s (then stays until the instructor points)
#   object/truck  single-hand pointing frames what the finger points at; a fast sweep trucks
#   gaze          looking at the camera for 1 s gives the instructor shot while it lasts (new:
#                 the paper had no gaze cue; a study participant asked for it); it ends 0.25 s
#                 after the look, but not within 1 s of its start
#   orbit         two-hand pointing orbits the fingertips' midpoint while the hands present
#                 (new: the paper ran a fixed 10 s arc); it ends 0.25 s after the hands drop, but
#                 not before the orbit shot's 3 s minimum dwell; an explicit cue (raise hand,
#                 single-hand pointing) interrupts it
#   action        the default: follow the hands
#
# Framing and angle run beside the shots: speech asks for tight framing or a high angle,
# a hand hidden behind the body (debounced) resets both.  When the planner reports the
# shot infeasible, the request becomes the shot library's nearest safe framing.
description: the paper's director (action by default, cues switch shots)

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
            - cue: facing_camera for 0.75s debounce 0.25s   # + the detector's 0.25 s: 1 s of looking
            - shot: instructor
              preempt: true
              dwell: 1s        # while the look lasts (the instructor shot's own dwell is 2 s)
          name: gaze
        - sequence:
            - cue: two_hand_point for 0.3s debounce 0.25s
            - set: {presenting: false}
            - shot: orbit
              preempt: true    # dwell: the orbit shot's min_dwell (3 s); paper.yaml: dwell 10s
        - sequence:
            - check: {presenting: true}
            - shot: instructor
        - shot: action
        - hold
      name: shots
  name: director
  policy: success_on_all
  synchronise: false
