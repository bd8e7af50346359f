main:
  sequence: {shot: action}
