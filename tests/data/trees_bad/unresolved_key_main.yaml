main:
  shot: "{which}"
