main:
  sequence:
    - cue: point
      debounce: -0.5s
    - shot: object
