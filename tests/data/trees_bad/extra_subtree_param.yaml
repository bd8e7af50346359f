subtrees:
  follow:
    params: {hand: cue}
    do:
      sequence: [{cue: "{hand}"}, {shot: object}]
main:
  subtree: follow
  hand: point_left
  speed: 2
