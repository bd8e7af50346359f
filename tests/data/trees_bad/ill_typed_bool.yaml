main:
  selector:
    - shot: object
      preempt: maybe
    - shot: action
