main:
  shot: objekt
