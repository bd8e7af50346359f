main:
  shot: action
  name: my.shot
