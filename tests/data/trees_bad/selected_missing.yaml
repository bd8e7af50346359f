main:
  parallel:
    - {shot: action, name: a}
  policy: success_on_selected
  selected: [b]
