name: figure-eight
description: person walking a 3 m figure eight in front of the robot
duration_s: 40
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial: {tilt_rad: 0.0666}
person:
  height_m: 1.8
  trajectory: {type: figure_eight, center_m: [3.0, 0.0], radius_m: 1.5, rate_radps: 0.3}
