# Section III.A of the paper: the person walks the circle of eq sim_2,
#   x = 0.5 - 0.4 cos(t), y = 0.5 - 0.4 sin(t),
# the robot starts at the origin, H = 100 px.
# Camera: 640x480 with f = 200 px (a wide 116 x 100 deg lens). With it, H = 100 px puts the
# robot about 1.7 m from the person, and the person's head is in view from the start.
name: paper-circle
description: paper III.A, person on the circle of eq sim_2, H = 100 px
duration_s: 30
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial:
    x_m: 0.0
    y_m: 0.0
    theta_rad: 1.3734    # facing the person's start (0.1, 0.5)
    tilt_rad: 0.3737     # looking at their centre point
person:
  height_m: 1.8
  trajectory: {type: circle, center_m: [0.5, 0.5], radius_m: 0.4, rate_radps: 1.0}
