blackboard: {locked: false}
main:
  sequence: [{set: {lockd: true}}, {shot: action}]
