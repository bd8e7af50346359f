blackboard: {framing: tight}
main: {shot: action}
