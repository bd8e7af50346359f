subtrees:
  s:
    params: {hold: seconds}
    do: {shot: action}
main: {subtree: s}
