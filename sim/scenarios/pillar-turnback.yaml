# The person walks a tight loop behind a pillar: they go behind it walking left and come out on
# its far side walking right, the other way from where they went. A prediction that runs on
# to the left is wrong; the re-acquisition gate must let the person back in (it grows with the
# prediction's uncertainty) without taking the bystander standing to the right.
name: pillar-turnback
description: walker turns behind a pillar and comes out walking the other way; noisy box, bystander
duration_s: 14
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 70}
robot:
  initial: {pan_rad: -0.15, tilt_rad: 0.08}
person:
  height_m: 1.75
  # Starts at (2.55, -0.61) and walks clockwise round (3.3, -0.2): left across the near side,
  # behind the pillar, back right along the far side.
  trajectory: {type: circle, center_m: [3.3, -0.2], radius_m: 0.86, rate_radps: -0.55,
               phase_rad: 0.5}
others:
  - height_m: 1.75
    trajectory: {type: static, start_m: [3.5, -2.0]}
world:
  occluders:
    - {center_m: [2.2, 0.35], size_m: [0.5, 0.5], height_m: 2.5}
sensor:
  model: noisy
  noise_px: 1.0
  latency_s: 0.05
# The predicted search (the default lost-target policy) is what this scenario exercises.
controller:
  lost_target: {policy: predict}
