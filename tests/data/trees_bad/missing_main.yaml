blackboard: {locked: false}
