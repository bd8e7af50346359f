subtrees:
  a:
    do: {subtree: b}
  b:
    do:
      sequence: [{cue: point}, {subtree: a}]
main:
  subtree: a
