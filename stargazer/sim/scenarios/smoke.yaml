# A 20-second script that fires several cues: for end-to-end tests.
name: smoke
description: Short take - work while asking for a closer look, point at a part, reset, raise a hand, point back.
seed: 3
props:                 # shape, size (m) and colour: drawn by the simulator, met by the pointing ray
  part: {at: [1.25, 0.12], shape: box, size: [0.08, 0.06, 0.06], colour: red}
  base: {at: [1.33, -0.05], shape: box, size: [0.16, 0.16, 0.06], colour: blue}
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
