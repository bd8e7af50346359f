subtrees:
  follow:
    params: {hand: cue}
    do:
      sequence: [{cue: "{hnd}"}, {shot: object}]
main:
  subtree: follow
  hand: point_left
