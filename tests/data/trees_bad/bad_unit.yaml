main:
  sequence:
    - cue: raise_hand for 1.0min
    - shot: instructor
