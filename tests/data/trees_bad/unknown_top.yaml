subtree:
  a: {do: {shot: action}}
main: {shot: action}
