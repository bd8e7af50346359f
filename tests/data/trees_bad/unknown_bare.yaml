main:
  selector: [resett, {shot: action}]
