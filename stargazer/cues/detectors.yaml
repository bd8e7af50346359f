# Cue detector parameters (stargazer/cues/detectors.py).  Override any subset with
# CueDetector(params="my.yaml"); unknown keys and bad values are reported as file:line:col.
# Times are seconds of the frames' own clock, distances metres in the robot base frame.

hands:
  window_s: 5.0            # hand spread: samples of the last 5 s
  spread_min: 0.10         # clip of the mean distance of the hands to their centroid
  spread_max: 0.25
  spread_default: 0.15     # until window_s of data exists
  hold_missing_s: 0.5      # a lost hand keeps its last position this long (never the other hand's)
  apart: 0.40              # hands_mid: a hand farther than this from the other one leaves the work (raised, behind
                           # the back, pointing away): its weight fades to 0 over apart_fade (m; working_hands.py, #14)
  apart_fade: 0.15
  apart_ahead_s: 0.3       # ... at the distance the tips will have this far ahead (their parting or closing speed)
  work_memory_s: 1.5       # where the hands have been working (hands_mid smoothed): the hand farther from it leaves
  landmarks: off           # hand tips (the action shot's hands_mid): 'fuse' = the skeleton's tip moved onto the
                           # gesture webcam's fingertip ray (landmark_camera), 'off' = the skeleton alone (off: on
                           # smoke it raised the action camera's jerk to 0.52x the baseline's; SHOTS.md, #14)
  joint_sigma: 0.006       # skeleton joint noise (m per axis): the tip's noise along the webcam ray
  landmark_px: 1.2         # landmark noise (px): the tip's noise across the ray, scaled by depth / focal
  landmark_gate: 0.03      # a fingertip ray farther than this from the skeleton's tip is not used (m)
  tip_accel: 0.0           # Kalman filter of each tip (constant velocity, white acceleration m/s^2/sqrt(Hz), e.g. 3.0
                           # with landmarks: fuse); 0 = off
  tip_lead_s: 0.0          # carry the filter's velocity this far ahead (s; the sensing latency)

landmark_camera:           # the gesture webcam the hand landmarks come from: the bundled set-up's, as simulated; with
                           # another webcam set its pose here (or hands.landmarks: off): rays that miss the skeleton's
                           # tips by more than hands.landmark_gate are not used, but a small pose error biases the tips
  position: [1.25, 0.0, 1.25]
  look_at: [1.3, 0.0, 0.0]
  down: [1.0, 0.0, 0.0]    # world direction that appears down in its image
  hfov_deg: 75.0

torso:
  time_constant_s: 0.35    # exponential smoothing of the shoulder-line normal
  min_shoulder_width: 0.12 # shoulders closer than this (seen edge-on) give no direction

pointing:
  threshold: 0.85          # classifier confidence for a pointing frame
  release_threshold: 0.5   # below this a frame counts against pointing (hysteresis band between)
  on_frames: 6             # consecutive pointing frames to switch on (prototype: about 7; 3 let a working
                           # hand that flickers through a point-like pose cut to the object shot)
  off_frames: 4            # consecutive non-pointing frames to switch off (prototype: about 10)
  hold_missing_s: 0.25     # landmarks lost for less than this keep the state
  focus: ray               # pointing_focus: 'ray' = what the wrist -> tip ray meets (a prop's centre, where
                           # it meets a prop wider than 0.25 m, or the table top), the paper's point below
                           # when it meets nothing or while the hand still reaches in (before it first holds
                           # still); 'paper' = always the paper's point (focus_distance beyond the fingertip)
  focus_distance: 0.12     # the paper's focus: this far beyond the fingertip along wrist -> tip
  ray_range: 1.5           # the ray looks this far from the fingertip (m)
  ray_margin: 0.03         # a prop grown by this on every side counts as hit (sensor noise on the finger)
  ray_still_speed: 0.15    # the ray's focus moves only while the fingertip is slower than this (m/s): a hand
                           # pulling back out of a point sweeps its ray across the bench; or while it moves
                           # across the finger held before, level (a sweep: the focus follows the ray)
  focus_hold_s: 1.5        # wrist and fingertip both lost while the point cue stays on: hold the last focus (and
                           # that fingertip, so the orbit keeps both tips) this long

raise_hand:
  margin: 0.05             # hand tip this far above its shoulder
  release_margin: 0.0      # hysteresis: falls back below shoulder + release_margin
  min_frames: 2            # consecutive frames (hold-free flag; the tree applies the 1 s hold)

sweep:
  window_s: 0.5            # fingertip trace examined
  min_speed: 0.15          # mean horizontal speed over the window, m/s
  min_straightness: 0.8    # net displacement / path length
  release_speed: 0.07      # below this for release_s the sweep ends
  release_s: 0.3
  settle_s: 0.35           # the hand must point this long first (its approach is no sweep)
  max_along: 0.7           # |cos| trace vs finger direction above this = reaching in/out, no sweep
  max_vertical: 0.5        # vertical / horizontal displacement above this = not horizontal
  confirm_s: 0.2           # the motion must last this long, the hand still pointing (a pull-back drops the pose)
  confirm_fraction: 0.8    # ... on at least this fraction of those frames, the newest one included

hidden:
  behind: 0.04             # hand this far behind the chest plane
  missing_s: 0.25          # or missing this long while the torso is tracked ...
  near_plane: 0.15         # ... having last been seen within this of the chest plane
  debounce_s: 0.2          # condition must hold this long
  min_on_s: 0.3            # the flag then stays true at least this long

facing:
  angle_deg: 20.0          # head direction within this of the camera
  release_deg: 28.0
  debounce_s: 0.25
  camera: [0.55, 0.0, 0.45] # where the robot camera is when the caller does not say
  hands_margin_deg: 5.0    # the face must point this much nearer the camera than the hands (a camera close
                           # in front of the hands is where someone watching their hands looks anyway)

speech:
  hold_s: 0.6              # speech_* flags stay true this long after an utterance is classified
  speaking_s: 2.0          # 'speaking' stays true this long after an utterance ends

subject:
  lost_s: 0.5              # no skeleton (or no head and no hands) this long -> subject_lost
  visible_hold_s: 0.2      # hands_visible / head_visible tolerate gaps this short

plausibility:              # the UDP input's gate (stargazer/cues/plausibility.py): failing frames are
                           # sensor glitches, dropped and counted as 'implausible'
  max_body_speed: 3.0      # m/s: the median joint moved faster than this since the last good frame
  jump_slack: 0.15         # m allowed on top of max_body_speed * dt (sensor noise, arrival jitter)
  max_bone: 0.8            # m: a bone (adjacent joints) longer than this
  reacquire_s: 0.5         # this long without a good frame: the next one with plausible bones is
                           # accepted wherever the body is (the tracker re-acquired it)
