main:
  oneshot: {shot: action}
  policy: always
