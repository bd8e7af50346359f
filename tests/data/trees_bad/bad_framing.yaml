main:
  sequence: [{cue: speech_tight}, {framing: closeup}]
