# The person walks past the robot and is hidden twice (someone walks between them): the box is
# invalid during the occlusions, the limit layer stops the base and pans towards where the
# person was last seen. A bystander stands nearby.
name: occlusion
description: walker hidden during [6, 7.5] s and [14, 16] s, tracker noise, a bystander
duration_s: 25
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial: {tilt_rad: 0.1171}
person:
  height_m: 1.75
  trajectory: {type: line, start_m: [1.7, 0.0], heading_rad: 0.5, speed_mps: 0.5}
others:
  - height_m: 1.7
    trajectory: {type: static, start_m: [3.0, -1.5]}
sensor:
  model: noisy
  noise_px: 1.5
  latency_s: 0.05
  dropout_prob: 0.01
  occlusions_s: [[6.0, 7.5], [14.0, 16.0]]
# The room fits the whole walk (the walk ends about 4 m short of the far wall).
world:
  room: {center_m: [6.0, 2.0], size_m: [22, 16]}
