# Study task (P4): clay model making - a small figure, much of it at tight framing, about 5 minutes.
name: clay
description: Knead, roll the body, shape the head, add facial features up close, add the wings, show the figure around.
seed: 31
props:                 # shape, size (m) and colour: drawn by the simulator, met by the pointing ray
  clay: {at: [1.30, 0.00], shape: sphere, size: [0.07], colour: brown}
  tools: {at: [1.16, 0.36], shape: box, size: [0.16, 0.05, 0.02], colour: grey}
  eyes: {at: [1.18, -0.34], shape: box, size: [0.05, 0.05, 0.01], colour: white}
  figure: {at: [1.30, 0.02, 0.10], shape: cylinder, size: [0.06, 0.06], colour: orange}
timeline:
  - do: raise_hand
    hand: left
    duration: 4.0
  - do: say
    text: Welcome, today we are making a little clay owl from a single block
  - do: idle
    duration: 12.0
  - do: point
    hand: left
    target: clay
    duration: 3.5
  - do: work
    region: clay
    radius: 0.14
    duration: 28.0
    speed: 0.3
  - do: say
    text: If you look closely you can see I'm pressing with my thumbs, not my palms
    intent: tight
  - do: work
    region: clay
    radius: 0.08
    duration: 30.0
    pose: pinch
  - do: point
    hand: right
    target: tools
    duration: 3.5
  - do: work
    region: figure
    radius: 0.07
    duration: 28.0
    pose: pinch
    speed: 0.2
  - do: hide_hand
    hand: right
  - do: work
    region: figure
    duration: 18.0
  - do: say
    text: Let me show you the whole shape from a top-down perspective
    intent: high
  - do: work
    region: figure
    duration: 16.0
  - do: hide_hand
    hand: left
  - do: point
    hand: left
    target: eyes
    duration: 3.5
  - do: say
    text: Take a closer look at how small these eye pieces are
    intent: tight
  - do: work
    region: figure
    radius: 0.06
    duration: 34.0
    pose: pinch
    speed: 0.15
  - do: sweep
    hand: right
    from: [1.24, -0.22, 0.05]
    to: [1.24, 0.26, 0.05]
    duration: 2.2
  - do: hide_hand
    hand: left
  - do: work
    region: figure
    duration: 18.0
  - do: point
    hand: right
    target: tools
    duration: 3.5
  - do: work
    region: figure
    radius: 0.08
    duration: 22.0
    speed: 0.2
  - do: say
    text: From the top you can see the wings are the same length
    intent: high
  - do: work
    region: figure
    duration: 18.0
  - do: hide_hand
    hand: right
  - do: work
    region: figure
    duration: 9.5
  - do: present_two_hands
    target: figure
    duration: 10.0
  - do: look_at_camera
    duration: 3.0
  - do: work
    region: figure
    duration: 10.0
  - do: raise_hand
    hand: right
    duration: 4.5
  - do: say
    text: And there is our owl, I hope you enjoyed making it with me
  - do: idle
    duration: 10.0
