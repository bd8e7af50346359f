main:
  selector:
    - reset: now
    - shot: action
