# The person walks past the robot's left side and on behind it, then stands. Their bearing
# sweeps from ahead to behind faster than the base turns on rule c4 alone, and beyond what the
# pan's range covers: the base has to take over the turn from the pan near its limit.
name: crossing-behind
description: person crosses past the robot's left and behind it, then stands; pan +-1.5 rad
duration_s: 14
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial: {pan_rad: 0.55, tilt_rad: 0.1171}
  pan: {min_rad: -1.5, max_rad: 1.5}
person:
  height_m: 1.8
  trajectory: {type: stop_and_go, start_m: [1.4, 0.9], heading_rad: 3.1416, speed_mps: 1.1,
               walk_s: 3.5, stop_s: 20.0, start_delay_s: 0.5}
sensor:
  model: noisy
  noise_px: 1.0
  latency_s: 0.05
# The predicted search (the default lost-target policy) is what this scenario exercises.
controller:
  lost_target: {policy: predict}
