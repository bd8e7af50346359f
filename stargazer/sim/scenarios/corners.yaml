# What a tutorial has and the other bundled scenarios lack (issue #14): pointing at the far
# corners of the bench, a wrist hidden for about 1 s while pointing, looking at the camera
# while working, a presentation shorter than the orbit, walking away and back, a 45 deg turn.
name: corners
description: A desk-lamp repair - far-corner parts, an occluded point, a glance at the viewer, a short show.
seed: 23
props:                 # shape, size (m) and colour: drawn by the simulator, met by the pointing ray
  lamp: {at: [1.30, 0.00], shape: cylinder, size: [0.14, 0.10], colour: white}
  drill: {at: [0.92, 0.66], shape: box, size: [0.16, 0.06, 0.08], colour: orange}
  tape: {at: [0.92, -0.66], shape: cylinder, size: [0.10, 0.05], colour: blue}
  bulb: {at: [1.22, 0.28], shape: sphere, size: [0.06], colour: yellow}
  screws: {at: [1.20, -0.30], shape: box, size: [0.06, 0.06, 0.02], colour: grey}
timeline:
  - do: raise_hand
    hand: right
    duration: 3.5
  - do: say
    text: Hi, today we fix a desk lamp that stopped working
  - do: idle
    duration: 3.0
  - do: point               # the far corner on the instructor's left: out of reach, the ray gets there
    hand: right
    target: drill
    duration: 3.5
  - do: work
    region: lamp
    duration: 8.0
  - do: point               # the other far corner
    hand: left
    target: tape
    duration: 3.5
  - do: work
    region: lamp
    duration: 6.0
  - do: point               # the wrist drops out of the skeleton for 1 s mid-point
    hand: right
    target: bulb
    duration: 4.5
    occlude: 1.0
  - do: look_at_camera      # a glance at the viewer while the hands keep working
    duration: 2.5
    offset: 3.0
  - do: work
    region: lamp
    duration: 9.0
  - do: present_two_hands   # shorter than the 10 s orbit
    target: lamp
    duration: 6.0
  - do: work
    region: lamp
    duration: 6.0
  - do: walk_to
    position: [2.25, 0.30]
  - do: idle
    duration: 2.0
  - do: walk_to             # back to the bench, straight into work
    position: [1.75, 0.0]
  - do: work
    region: lamp
    duration: 8.0
  - do: turn                # a 45 deg torso turn while working
    yaw: 45
    duration: 1.2
  - do: work
    region: screws
    duration: 8.0
  - do: turn
    yaw: 0
    duration: 1.2
  - do: work
    region: lamp
    duration: 5.0
  - do: point
    hand: left
    target: screws
    duration: 3.5
  - do: raise_hand
    hand: right
    duration: 3.5
  - do: say
    text: That's it, the lamp works again, thanks for watching
  - do: idle
    duration: 3.0
