# The person steps out of the view sideways faster than the pan can follow (1.4 m/s at 1.6 m,
# about 0.9 rad/s, with the pan limited to 0.6 rad/s), then stands. The search must keep turning
# (pan and base) towards where they went, and find them standing there.
name: sideways-exit
description: person leaves the view sideways faster than the pan can turn, then stands; noisy box
duration_s: 12
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial: {tilt_rad: 0.1171}
  pan: {max_rate: 0.6}
person:
  height_m: 1.8
  trajectory: {type: stop_and_go, start_m: [1.6, -0.3], heading_rad: 1.5708, speed_mps: 1.4,
               walk_s: 2.0, stop_s: 20.0, start_delay_s: 1.0}
sensor:
  model: noisy
  noise_px: 1.0
  latency_s: 0.05
# The predicted search (the default lost-target policy) is what this scenario exercises.
controller:
  lost_target: {policy: predict}
