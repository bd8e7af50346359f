main:
  timeout: soon
  do: {shot: action}
