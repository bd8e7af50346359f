main:
  sequence: [{cue: point}, {shot: object}
