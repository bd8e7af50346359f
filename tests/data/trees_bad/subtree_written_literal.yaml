subtrees:
  latch:
    params: {flag: bool}
    do:
      sequence: [{set: {flag: true}}, {shot: action}]
main:
  subtree: latch
  flag: true
