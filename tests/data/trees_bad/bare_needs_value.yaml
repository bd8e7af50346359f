main:
  selector: [sequence, {shot: action}]
