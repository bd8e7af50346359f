main:
  sequence:
    - cue: point
      cue: raise_hand
