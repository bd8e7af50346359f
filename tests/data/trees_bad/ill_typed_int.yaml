main:
  retry: three
  do: {shot: action}
