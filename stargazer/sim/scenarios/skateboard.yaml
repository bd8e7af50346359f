# Study task (P2): skateboard maintenance - swap the bearings of a wheel, about 4 minutes.
name: skateboard
description: Take a wheel off the truck, press out the bearings, clean them, press them back, refit the wheel.
seed: 21
props:                 # shape, size (m) and colour: drawn by the simulator, met by the pointing ray
  board: {at: [1.36, 0.05, 0.10], shape: box, size: [0.22, 0.60, 0.02], colour: wood}
  wheel: {at: [1.26, -0.22], shape: cylinder, size: [0.06, 0.04], colour: white}
  tool: {at: [1.16, 0.34], shape: box, size: [0.14, 0.03, 0.02], colour: grey}
  bearings: {at: [1.18, -0.40], shape: cylinder, size: [0.03, 0.01], colour: black}
  truck: {at: [1.32, -0.12, 0.13], shape: box, size: [0.06, 0.18, 0.04], colour: grey}
timeline:
  - do: raise_hand
    hand: right
    duration: 4.0
  - do: say
    text: Hey, I'm going to show you how to swap the bearings on your skateboard wheels
  - do: idle
    duration: 12.0
  - do: say
    text: You only need a skate tool and a fresh set of bearings
  - do: point
    hand: right
    target: tool
    duration: 3.5
  - do: point
    hand: left
    target: bearings
    duration: 3.5
  - do: work
    region: truck
    duration: 22.0
    speed: 0.3
  - do: say
    text: Pay more attention to how I hold the nut while I turn the axle
    intent: tight
  - do: work
    region: truck
    radius: 0.07
    pose: pinch
    duration: 20.0
  - do: hide_hand
    hand: left
  - do: work
    region: wheel
    duration: 26.0
  - do: sweep
    hand: right
    from: [1.22, 0.30, 0.04]
    to: [1.22, -0.20, 0.04]
    duration: 2.2
  - do: work
    region: wheel
    duration: 20.0
  - do: say
    text: It's easier to see from above how the spacer sits between the two bearings
    intent: high
  - do: work
    region: wheel
    radius: 0.08
    duration: 18.0
  - do: hide_hand
    hand: right
  - do: raise_hand
    hand: left
    duration: 4.0
  - do: say
    text: A quick tip, spin the wheel to check it rolls freely before you refit it
  - do: idle
    duration: 10.0
  - do: point
    hand: right
    target: truck
    duration: 3.5
  - do: work
    region: truck
    duration: 26.0
    speed: 0.3
  - do: turn
    yaw: -18
    duration: 1.2
  - do: work
    region: truck
    duration: 14.0
  - do: turn
    yaw: 0
  - do: present_two_hands
    target: wheel
    duration: 10.0
  - do: work
    region: board
    duration: 14.0
  - do: look_at_camera
    duration: 3.0
  - do: work
    region: board
    duration: 8.0
  - do: raise_hand
    hand: right
    duration: 4.0
  - do: say
    text: That's it, your board is ready to roll, see you next time
  - do: idle
    duration: 10.0
