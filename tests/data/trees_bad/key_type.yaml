blackboard: {count: 3}
main:
  shot: "{count}"
