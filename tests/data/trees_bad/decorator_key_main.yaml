blackboard: {patience: 2.0}
main:
  timeout: "{patience}"
  do: hold
