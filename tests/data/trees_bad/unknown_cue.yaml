main:
  sequence:
    - cue: raise_hnd for 1s
    - shot: instructor
