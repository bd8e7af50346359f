# A 20-second script that fires several cues: for end-to-end tests.
name: smoke
description: Short take - work while asking for a closer look, point at a part, reset, raise a hand, point back.
seed: 3
props:
  part: [1.25, 0.12, 0.03]
  base: [1.33, -0.05, 0.03]
timeline:
  - do: say
    text: If you look closer you can see the notch
    intent: tight
  - do: work
    region: base
    duration: 5.5
  - do: point
    hand: right
    target: part
    duration: 3.2
  - do: work
    region: base
    duration: 3.5
  - do: hide_hand
    hand: left
    duration: 2.2
  - do: raise_hand
    hand: left
    duration: 3.2
  - do: point
    hand: left
    target: base
    duration: 2.8
