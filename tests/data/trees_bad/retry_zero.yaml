main:
  retry: 0
  do: {shot: action}
