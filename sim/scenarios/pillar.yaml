# The walker crosses the robot's view at about 3 m and passes behind a pillar 1.8 m away. With
# --sensor vision the rendered camera loses them (FlowTrack++ enters its failure state, the limit
# layer holds the robot still) and the tracker re-finds them when they reappear on the other
# side; small frames keep the rendered run fast. The hold policy matters: a sweep turns towards
# where the box was last seen, and a box that lagged on the pillar's edge points the wrong way.
# The ideal and noisy sensors see the same pillar: no box while more than half of the person is
# hidden.
name: pillar
description: walker passes behind a pillar and reappears; rendered camera, 320x240 frames
duration_s: 6
camera: {width_px: 320, height_px: 240, fx_px: 120}
target: {H_px: 36}
robot:
  initial: {tilt_rad: 0.1}
person:
  height_m: 1.75
  trajectory: {type: line, start_m: [3.0, 0.9], heading_rad: -1.5708, speed_mps: 0.5,
               start_delay_s: 0.5}
controller:
  lost_target: {policy: hold}
world:
  occluders:
    - {center_m: [1.8, 0.0], size_m: [0.5, 0.5], height_m: 2.5}
