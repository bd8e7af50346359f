# Subtrees shared by the bundled directors (import: [common.yaml]).
subtrees:
  speech_modifiers:
    description: speech intents set framing and angle; a hidden hand resets both (debounced)
    do:
      selector:
        - sequence: [{cue: hand_hidden for 0.3s}, reset]
        - sequence: [{cue: speech_normal}, reset]
        - sequence: [{cue: speech_tight}, {framing: tight}]
        - sequence: [{cue: speech_high}, {angle: high}]

  recovery:
    description: subject lost -> hold the last framing, widen after a timeout
    params:
      patience: {type: duration, default: 2s}
    do:
      sequence:
        - cue: subject_lost for 0.2s
        - selector:
            - timeout: "{patience}"
              do: hold
            - widen
          memory: true          # once widened, stay wide until the subject is back
          name: hold_then_widen

  pointing:
    description: single-hand pointing -> object shot following the hand; a fast sweep -> truck
    params:
      presenting: bool          # cleared: pointing ends an instructor shot
    do:
      sequence:
        - cue: point debounce 0.3s
        - inverter: {cue: two_hand_forming debounce 0.5s} # a two-hand point forming or ending is no single-hand point
        - set: {presenting: false}
        - selector:
            - sequence:
                - cue: sweep debounce 0.5s
                - shot: truck
                  preempt: true
            - shot: object
              preempt: true
