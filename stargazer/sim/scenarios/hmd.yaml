# Study task: head-mounted display set-up - unbox, fit the strap, pair the controllers, about 4 minutes.
name: hmd
description: Unbox the headset, adjust the head strap, insert the lens spacer, pair both controllers.
seed: 41
props:                 # shape, size (m) and colour: drawn by the simulator, met by the pointing ray
  headset: {at: [1.32, 0.02], shape: box, size: [0.18, 0.12, 0.10], colour: black}
  box: {at: [1.18, 0.40], shape: box, size: [0.20, 0.16, 0.20], colour: wood}
  controllers: {at: [1.20, -0.38], shape: box, size: [0.12, 0.10, 0.06], colour: grey}
  strap: {at: [1.36, 0.10, 0.11], shape: box, size: [0.05, 0.10, 0.02], colour: grey}
  cable: {at: [1.14, 0.18], shape: box, size: [0.20, 0.015, 0.015], colour: black}
instructor:
  position: [1.76, 0.0]
timeline:
  - do: raise_hand
    hand: right
    duration: 4.0
  - do: say
    text: Hi, this video walks you through setting up your new headset
  - do: idle
    duration: 12.0
  - do: point
    hand: right
    target: box
    duration: 3.5
  - do: walk_to
    position: [1.75, 0.22]
  - do: work
    region: box
    duration: 18.0
    speed: 0.35
  - do: walk_to
    position: [1.75, 0.0]
  - do: work
    region: headset
    duration: 22.0
  - do: say
    text: It is better to look from the top to see how I take the headband off
    intent: high
  - do: work
    region: strap
    duration: 20.0
  - do: hide_hand
    hand: left
  - do: say
    text: Pay more attention to the small tab on the lens spacer
    intent: tight
  - do: work
    region: headset
    radius: 0.07
    pose: pinch
    duration: 24.0
  - do: hide_hand
    hand: right
  - do: point
    hand: left
    target: controllers
    duration: 3.5
  - do: point
    hand: right
    target: cable
    duration: 3.5
  - do: work
    region: controllers
    duration: 24.0
  - do: sweep
    hand: left
    from: [1.24, -0.36, 0.05]
    to: [1.24, 0.0, 0.05]
    duration: 1.6
  - do: work
    region: controllers
    duration: 20.0
  - do: turn
    yaw: 15
  - do: work
    region: headset
    duration: 14.0
  - do: turn
    yaw: 0
  - do: present_two_hands
    target: headset
    duration: 10.0
  - do: work
    region: headset
    duration: 12.0
  - do: look_at_camera
    duration: 3.0
  - do: work
    region: headset
    duration: 8.0
  - do: raise_hand
    hand: left
    duration: 4.0
  - do: say
    text: Now you are ready to put it on and start your first session
  - do: idle
    duration: 10.0
