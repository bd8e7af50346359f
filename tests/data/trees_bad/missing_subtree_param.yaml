subtrees:
  follow:
    params: {hand: cue}
    do:
      sequence: [{cue: "{hand}"}, {shot: object}]
main:
  subtree: follow
