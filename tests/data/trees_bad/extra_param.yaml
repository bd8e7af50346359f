main:
  sequence:
    - cue: point
      fro: 1s
    - shot: object
