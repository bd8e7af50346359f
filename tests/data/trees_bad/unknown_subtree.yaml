subtrees:
  follow:
    do: {shot: object}
main:
  subtree: folow
