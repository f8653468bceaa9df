# A person standing still, off-centre in view: the closed loop should settle every error.
name: static
description: standing person off-centre in view, ideal sensor
duration_s: 15
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial: {tilt_rad: 0.05}
person:
  height_m: 1.8
  trajectory: {type: static, start_m: [3.0, 0.8]}
