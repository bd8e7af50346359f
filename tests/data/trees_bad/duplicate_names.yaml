main:
  selector:
    - sequence: [{cue: point}, {shot: object}]
      name: pick
    - sequence: [{cue: raise_hand}, {shot: instructor}]
      name: pick
