# The paper's training task: a short Lego assembly tutorial that uses every cue at least once.
name: lego
description: Build a small Lego car - greet, show the parts, assemble, closer look, top view, orbit, goodbye.
seed: 11
props:                 # shape, size (m) and colour: drawn by the simulator, met by the pointing ray
  baseplate: {at: [1.32, 0.00], shape: box, size: [0.26, 0.26, 0.01], colour: green}
  wheels: {at: [1.22, -0.32], shape: cylinder, size: [0.07, 0.03], colour: black}
  bricks: {at: [1.20, 0.30], shape: box, size: [0.10, 0.08, 0.04], colour: red}
  roof: {at: [1.18, 0.10], shape: box, size: [0.08, 0.06, 0.03], colour: blue}
  car: {at: [1.30, 0.00, 0.04], shape: box, size: [0.14, 0.08, 0.06], colour: yellow}
timeline:
  - do: raise_hand
    hand: right
    duration: 3.5
  - do: say
    text: Hi everyone, today we are going to build a little Lego car together
  - do: idle
    duration: 4.0
  - do: point
    hand: right
    target: bricks
    duration: 3.5
  - do: say
    text: These are the bricks for the body and here are the wheels
  - do: point
    hand: left
    target: wheels
    duration: 3.5
  - do: work
    region: baseplate
    duration: 14.0
  - do: say
    text: If you look closer you can see the axle clicks into the groove
    intent: tight
  - do: work
    region: baseplate
    radius: 0.08
    duration: 12.0
    pose: pinch
  - do: hide_hand
    hand: left
  - do: sweep
    hand: right
    from: [1.22, 0.25, 0.03]
    to: [1.22, -0.25, 0.03]
    duration: 2.0
  - do: work
    region: baseplate
    duration: 12.0
  - do: say
    text: Let's look from the top to see how the roof lines up with the body
    intent: high
  - do: work
    region: car
    duration: 12.0
  - do: hide_hand
    hand: right
  - do: turn
    yaw: 20
    duration: 1.2
  - do: work
    region: car
    duration: 8.0
  - do: turn
    yaw: 0
    duration: 1.2
  - do: present_two_hands
    target: car
    duration: 10.0
  - do: work
    region: car
    duration: 6.0
  - do: walk_to
    position: [1.75, 0.25]
  - do: work
    region: [1.28, 0.22, 0.03]
    duration: 6.0
  - do: walk_to
    position: [1.75, 0.0]
  - do: look_at_camera
    duration: 3.0
  - do: work
    region: car
    duration: 6.0
  - do: raise_hand
    hand: left
    duration: 3.5
  - do: say
    text: And that's our finished car, thanks for building along with me
  - do: idle
    duration: 4.0
