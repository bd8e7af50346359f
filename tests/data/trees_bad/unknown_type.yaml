main:
  sequense: [{shot: action}]
