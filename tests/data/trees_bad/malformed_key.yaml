blackboard: {which: action}
main:
  shot: "{which"
