main:
  sequence:
    - cue: raise_hand during 1s
    - shot: instructor
