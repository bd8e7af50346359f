blackboard: {locked: false}
main:
  sequence: [{set: {locked: yes please}}, {shot: action}]
