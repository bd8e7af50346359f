main:
  sequence: [{set: {shot: object}}, {shot: action}]
