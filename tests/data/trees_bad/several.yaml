main:
  selector:
    - cue: raise_hnd
    - shot: objekt
    - timeout: 1 hour
      do: hold
